#include "server/core/opencv_yaml.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <limits>

namespace kerf {
namespace {

std::string Trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(" \t");
  return s.substr(a, b - a + 1);
}

// Cuts a comment: '#' at the start or after whitespace, outside quotes.
std::string StripComment(const std::string& line) {
  char quote = 0;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quote) {
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '#' && (i == 0 || line[i - 1] == ' ' || line[i - 1] == '\t')) {
      return line.substr(0, i);
    }
  }
  return line;
}

std::string LineError(int line, const std::string& what) {
  return "line " + std::to_string(line) + ": " + what;
}

bool IsKeyChar(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' ||
         c == '/';
}

// "key: value" / "key:value" -> key, value; false when the text is not one.
bool SplitKey(const std::string& text, std::string* key, std::string* value) {
  const size_t colon = text.find(':');
  if (colon == std::string::npos || colon == 0) return false;
  const std::string k = Trim(text.substr(0, colon));
  if (k.empty()) return false;
  for (const char c : k) {
    if (!IsKeyChar(c)) return false;
  }
  *key = k;
  *value = Trim(text.substr(colon + 1));
  return true;
}

bool IsSequenceItem(const std::string& content) {
  return content[0] == '-' && (content.size() == 1 || content[1] == ' ');
}

// A content line: comment stripped, indentation measured.
struct Line {
  size_t raw = 0;  // index into the raw lines
  int number = 0;  // 1-based
  int indent = 0;
  std::string content;  // trimmed
};

Status SplitLines(const std::string& text, std::vector<std::string>* raw,
                  std::vector<Line>* lines) {
  size_t start = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;  // byte order mark
  while (start <= text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    raw->push_back(line);
    start = end + 1;
  }
  bool seen_content = false, seen_document_start = false;
  for (size_t li = 0; li < raw->size(); ++li) {
    const int number = static_cast<int>(li) + 1;
    const std::string& r = (*raw)[li];
    const size_t first_char = r.find_first_not_of(" \t");
    if (first_char != std::string::npos && r.find('\t') < first_char) {
      return Status::Error(LineError(number, "tabs are not allowed for indentation"));
    }
    const std::string line = StripComment(r);
    const std::string trimmed = Trim(line);
    if (trimmed.empty()) continue;
    if (trimmed[0] == '%' && line[0] == '%') {
      if (seen_content) return Status::Error(LineError(number, "directive after content"));
      continue;
    }
    if (line.compare(0, 3, "---") == 0) {
      if (trimmed.size() > 3) {
        return Status::Error(LineError(number, "unexpected text after '---'"));
      }
      if (seen_document_start || seen_content) {
        return Status::Error(LineError(number, "more than one YAML document"));
      }
      seen_document_start = true;
      continue;
    }
    if (line.compare(0, 3, "...") == 0 && trimmed == "...") break;
    seen_content = true;
    lines->push_back({li, number, static_cast<int>(line.find_first_not_of(' ')), trimmed});
  }
  return Status::Ok();
}

class Parser {
 public:
  Parser(const std::vector<std::string>& raw, const std::vector<Line>& lines)
      : raw_(raw), lines_(lines) {}

  Status ParseDocument(YamlNode* root) {
    if (lines_.empty()) return Status::Ok();
    const int indent = lines_[0].indent;
    KERF_RETURN_IF_ERROR(ParseBlock(indent, 0, root));
    if (at_ < lines_.size()) return Status::Error(LineError(Cur().number, "bad indentation"));
    return Status::Ok();
  }

 private:
  bool Valid() const { return at_ < lines_.size(); }
  const Line& Cur() const { return lines_[at_]; }
  int CurIndent() const { return override_ ? override_indent_ : Cur().indent; }
  const std::string& CurContent() const { return override_ ? override_content_ : Cur().content; }
  void Advance() {
    override_ = false;
    ++at_;
  }

  Status CheckDepth(int depth) const {
    if (depth > kMaxYamlDepth) {
      return Status::Error(
          LineError(Valid() ? Cur().number : 0,
                    "nested deeper than " + std::to_string(kMaxYamlDepth) + " levels"));
    }
    return Status::Ok();
  }

  // A map or a sequence whose first line is the current one.
  Status ParseBlock(int indent, int depth, YamlNode* out) {
    KERF_RETURN_IF_ERROR(CheckDepth(depth));
    out->line = Cur().number;
    if (IsSequenceItem(CurContent())) return ParseSequence(indent, depth, out);
    return ParseMap(indent, depth, out);
  }

  Status ParseMap(int indent, int depth, YamlNode* out) {
    out->kind = YamlNode::Kind::kMap;
    while (Valid() && CurIndent() == indent && !IsSequenceItem(CurContent())) {
      const int number = Cur().number;
      std::string key, value;
      if (!SplitKey(CurContent(), &key, &value)) {
        return Status::Error(
            LineError(number, "expected 'key: value', got '" + CurContent() + "'"));
      }
      if (out->Find(key) != nullptr) {
        return Status::Error(LineError(number, "duplicate key " + key));
      }
      out->entries.emplace_back(key, YamlNode());
      YamlNode& child = out->entries.back().second;
      KERF_RETURN_IF_ERROR(ParseValue(indent, value, /*map_value=*/true, depth + 1, &child));
    }
    if (Valid() && CurIndent() > indent) {
      return Status::Error(LineError(Cur().number, "bad indentation"));
    }
    if (Valid() && CurIndent() == indent) {
      return Status::Error(LineError(Cur().number, "a list item where a key was expected"));
    }
    return Status::Ok();
  }

  Status ParseSequence(int indent, int depth, YamlNode* out) {
    out->kind = YamlNode::Kind::kSequence;
    while (Valid() && CurIndent() == indent && IsSequenceItem(CurContent())) {
      const std::string& content = CurContent();
      const size_t offset = content.find_first_not_of(' ', 1);
      const std::string text = offset == std::string::npos ? "" : content.substr(offset);
      out->items.emplace_back();
      YamlNode& item = out->items.back();
      std::string key, value;
      if (!text.empty() && text[0] != '[' && text[0] != '{' && text[0] != '"' && text[0] != '\'' &&
          SplitKey(text, &key, &value)) {
        // "- key: value": a map whose first key sits after the dash.
        override_ = true;
        override_indent_ = indent + static_cast<int>(offset);
        override_content_ = text;
        KERF_RETURN_IF_ERROR(ParseBlock(override_indent_, depth + 1, &item));
      } else {
        KERF_RETURN_IF_ERROR(ParseValue(indent, text, /*map_value=*/false, depth + 1, &item));
      }
    }
    if (Valid() && CurIndent() > indent) {
      return Status::Error(LineError(Cur().number, "bad indentation"));
    }
    return Status::Ok();
  }

  // The value after "key:" or "- " on the current line; consumes that line
  // and any lines the value spans.
  Status ParseValue(int parent_indent, std::string value, bool map_value, int depth,
                    YamlNode* out) {
    KERF_RETURN_IF_ERROR(CheckDepth(depth));
    const Line line = Cur();
    out->line = line.number;
    if (!value.empty() && value[0] == '!') {
      const size_t end = value.find(' ');
      out->tag = value.substr(0, end);
      value = end == std::string::npos ? "" : Trim(value.substr(end));
    }
    if (!value.empty() && value[0] == '&') {  // anchor: kept out, value read
      const size_t end = value.find(' ');
      value = end == std::string::npos ? "" : Trim(value.substr(end));
    }
    if (value.empty()) {
      Advance();
      if (Valid() && CurIndent() > parent_indent) return ParseBlock(CurIndent(), depth, out);
      if (map_value && Valid() && CurIndent() == parent_indent && IsSequenceItem(CurContent())) {
        return ParseSequence(parent_indent, depth, out);
      }
      out->kind = YamlNode::Kind::kNull;
      return Status::Ok();
    }
    if (value[0] == '[' || value[0] == '{') {
      std::string flow;
      size_t end_raw = line.raw;
      KERF_RETURN_IF_ERROR(CollectFlow(value, line, &flow, &end_raw));
      size_t pos = 0;
      KERF_RETURN_IF_ERROR(ParseFlow(flow, &pos, depth, line.number, out));
      while (pos < flow.size() && flow[pos] == ' ') ++pos;
      if (pos != flow.size()) {
        return Status::Error(LineError(
            static_cast<int>(end_raw) + 1,
            std::string("unexpected text after '") + (value[0] == '[' ? ']' : '}') + "'"));
      }
      override_ = false;
      while (Valid() && Cur().raw <= end_raw) ++at_;
      return Status::Ok();
    }
    Advance();
    if (value[0] == '*' || value[0] == '|' || value[0] == '>') {
      // Alias or block scalar: not used by calibration files, skipped.
      out->kind = YamlNode::Kind::kOther;
      while (value[0] != '*' && Valid() && CurIndent() > parent_indent) Advance();
      return Status::Ok();
    }
    return ParseScalar(value, line.number, out);
  }

  static Status ParseScalar(const std::string& value, int line, YamlNode* out) {
    out->kind = YamlNode::Kind::kScalar;
    if (value[0] == '"' || value[0] == '\'') {
      if (value.size() < 2 || value.back() != value[0]) {
        return Status::Error(LineError(line, "unterminated quoted string"));
      }
      out->scalar = value.substr(1, value.size() - 2);
      out->quoted = true;
      return Status::Ok();
    }
    out->scalar = value;
    return Status::Ok();
  }

  // Joins a flow collection that starts with `first` (the rest of `line`)
  // and may continue on the following raw lines, up to its closing bracket.
  Status CollectFlow(const std::string& first, const Line& line, std::string* flow,
                     size_t* end_raw) const {
    int depth = 0;
    char quote = 0;
    flow->clear();
    for (size_t li = line.raw; li < raw_.size(); ++li) {
      const std::string text = li == line.raw ? first : StripComment(raw_[li]);
      for (size_t i = 0; i < text.size(); ++i) {
        const char c = text[i];
        flow->push_back(c);
        if (quote) {
          if (c == quote) quote = 0;
        } else if (c == '"' || c == '\'') {
          quote = c;
        } else if (c == '[' || c == '{') {
          ++depth;
        } else if (c == ']' || c == '}') {
          --depth;
        }
        if (depth == 0 && !quote) {
          // The rest of the line is kept: ParseFlow stops at the bracket and
          // the caller refuses text after it.
          *end_raw = li;
          flow->append(text.substr(i + 1));
          return Status::Ok();
        }
      }
      flow->push_back(' ');
    }
    return Status::Error(LineError(line.number, std::string("unterminated '") + first[0] + "'"));
  }

  static void SkipSpaces(const std::string& s, size_t* pos) {
    while (*pos < s.size() && s[*pos] == ' ') ++*pos;
  }

  // A flow node at s[*pos]: [a, b], {k: v} or a scalar ending at , ] }.
  Status ParseFlow(const std::string& s, size_t* pos, int depth, int line, YamlNode* out) {
    if (depth > kMaxYamlDepth) {
      return Status::Error(
          LineError(line, "nested deeper than " + std::to_string(kMaxYamlDepth) + " levels"));
    }
    out->line = line;
    SkipSpaces(s, pos);
    if (*pos >= s.size()) return Status::Error(LineError(line, "empty item in a list"));
    const char open = s[*pos];
    if (open == '[' || open == '{') {
      const char close = open == '[' ? ']' : '}';
      out->kind = open == '[' ? YamlNode::Kind::kSequence : YamlNode::Kind::kMap;
      ++*pos;
      SkipSpaces(s, pos);
      if (*pos < s.size() && s[*pos] == close) {
        ++*pos;
        return Status::Ok();
      }
      while (true) {
        SkipSpaces(s, pos);
        if (*pos < s.size() && s[*pos] == close) {  // trailing comma
          ++*pos;
          return Status::Ok();
        }
        if (*pos < s.size() && s[*pos] == ',') {
          return Status::Error(LineError(line, "empty item in a list"));
        }
        if (open == '[') {
          out->items.emplace_back();
          KERF_RETURN_IF_ERROR(ParseFlow(s, pos, depth + 1, line, &out->items.back()));
        } else {
          const size_t colon = s.find(':', *pos);
          std::string key = colon == std::string::npos ? "" : Trim(s.substr(*pos, colon - *pos));
          bool ok = !key.empty();
          for (const char c : key) ok = ok && IsKeyChar(c);
          if (!ok) return Status::Error(LineError(line, "expected 'key: value' in a flow map"));
          if (out->Find(key) != nullptr) {
            return Status::Error(LineError(line, "duplicate key " + key));
          }
          *pos = colon + 1;
          out->entries.emplace_back(key, YamlNode());
          KERF_RETURN_IF_ERROR(ParseFlow(s, pos, depth + 1, line, &out->entries.back().second));
        }
        SkipSpaces(s, pos);
        if (*pos >= s.size()) return Status::Error(LineError(line, "mismatched brackets"));
        if (s[*pos] == ',') {
          ++*pos;
          continue;
        }
        if (s[*pos] == close) {
          ++*pos;
          return Status::Ok();
        }
        return Status::Error(LineError(line, "mismatched brackets"));
      }
    }
    if (open == ']' || open == '}') return Status::Error(LineError(line, "mismatched brackets"));
    // Scalar up to the next top-level separator.
    const size_t start = *pos;
    char quote = 0;
    while (*pos < s.size()) {
      const char c = s[*pos];
      if (quote) {
        if (c == quote) quote = 0;
      } else if (c == '"' || c == '\'') {
        quote = c;
      } else if (c == ',' || c == ']' || c == '}') {
        break;
      } else if (c == '[' || c == '{') {
        return Status::Error(LineError(line, "mismatched brackets"));
      }
      ++*pos;
    }
    const std::string token = Trim(s.substr(start, *pos - start));
    if (token.empty()) return Status::Error(LineError(line, "empty item in a list"));
    return ParseScalar(token, line, out);
  }

  const std::vector<std::string>& raw_;
  const std::vector<Line>& lines_;
  size_t at_ = 0;
  // "- key: value" re-reads the current line as "key: value" at a deeper
  // indentation.
  bool override_ = false;
  int override_indent_ = 0;
  std::string override_content_;
};

}  // namespace

const YamlNode* YamlNode::Find(const std::string& key) const {
  if (kind != Kind::kMap) return nullptr;
  for (const auto& [k, v] : entries) {
    if (k == key) return &v;
  }
  return nullptr;
}

bool ParseYamlNumber(const std::string& token, double* value) {
  if (token.empty() || token.size() > 64) return false;
  std::string t = token;
  double sign = 1.0;
  if (t[0] == '+' || t[0] == '-') {
    if (t[0] == '-') sign = -1.0;
    t = t.substr(1);
  }
  std::string lower = t;
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower == ".inf") {
    *value = sign * std::numeric_limits<double>::infinity();
    return true;
  }
  if (lower == ".nan") {
    *value = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  bool digit = false;
  for (const char c : t) {
    if (std::isdigit(static_cast<unsigned char>(c))) {
      digit = true;
    } else if (c != '.' && c != 'e' && c != 'E' && c != '+' && c != '-') {
      return false;
    }
  }
  if (!digit) return false;
  char* end = nullptr;
  const double v = std::strtod(token.c_str(), &end);
  if (end != token.c_str() + token.size()) return false;
  *value = v;
  return true;
}

Status ParseOpenCvYaml(const std::string& text, YamlNode* root) {
  *root = YamlNode();
  std::vector<std::string> raw;
  std::vector<Line> lines;
  KERF_RETURN_IF_ERROR(SplitLines(text, &raw, &lines));
  Parser parser(raw, lines);
  return parser.ParseDocument(root);
}

}  // namespace kerf
