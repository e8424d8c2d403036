#include "server/web/web_auth.h"

#include <algorithm>
#include <cctype>

#include "server/core/atomic_file.h"
#include "server/service/web_config.h"

namespace kerf::web {

Status LoadAccessToken(const std::string& path, std::string* token) {
  std::string text;
  KERF_RETURN_IF_ERROR(ReadFileToString(path, &text).WithContext("web.token_file"));
  const auto not_space = [](unsigned char c) { return !std::isspace(c); };
  text.erase(text.begin(), std::find_if(text.begin(), text.end(), not_space));
  text.erase(std::find_if(text.rbegin(), text.rend(), not_space).base(), text.end());
  if (text.size() < 16) {
    return Status::Error("web.token_file: " + path + ": the token must be at least 16 characters");
  }
  for (unsigned char c : text) {
    if (!std::isalnum(c) && std::string("._~-").find(static_cast<char>(c)) == std::string::npos) {
      return Status::Error("web.token_file: " + path +
                           ": one line of [A-Za-z0-9._~-] expected (URL-safe: e.g. openssl rand "
                           "-hex 24)");
    }
  }
  *token = text;
  return Status::Ok();
}

bool TokensEqual(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  const std::string& longer = a.size() >= b.size() ? a : b;
  for (size_t i = 0; i < longer.size(); ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= static_cast<unsigned char>(x ^ y);
  }
  return diff == 0;
}

std::string BearerToken(const std::string& h) {
  const std::string scheme = "bearer ";
  if (h.size() <= scheme.size()) return "";
  for (size_t i = 0; i < scheme.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(h[i])) != scheme[i]) return "";
  }
  std::string t = h.substr(scheme.size());
  t.erase(0, t.find_first_not_of(' '));
  return t;
}

std::string HostOf(const std::string& value) {
  std::string s = value;
  const size_t scheme = s.find("://");
  if (scheme != std::string::npos) s = s.substr(scheme + 3);
  const size_t slash = s.find('/');
  if (slash != std::string::npos) s = s.substr(0, slash);
  std::string host;
  if (!s.empty() && s[0] == '[') {
    const size_t close = s.find(']');
    host = close == std::string::npos ? s.substr(1) : s.substr(1, close - 1);
  } else {
    host = s.substr(0, s.find(':'));
  }
  std::transform(host.begin(), host.end(), host.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return host;
}

bool HostAllowed(const std::string& host_header, bool token_required) {
  if (token_required) return true;  // the token is the protection
  return service::IsLoopbackHost(HostOf(host_header));
}

bool OriginAllowed(const std::string& origin_header, const std::string& host_header) {
  if (origin_header.empty()) return true;  // not a browser page (tools, tests)
  // Authority with the port: a page on another loopback port is another site.
  auto authority = [](std::string s) {
    const size_t scheme = s.find("://");
    if (scheme != std::string::npos) s = s.substr(scheme + 3);
    const size_t slash = s.find('/');
    if (slash != std::string::npos) s = s.substr(0, slash);
    std::transform(s.begin(), s.end(), s.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return s;
  };
  return authority(origin_header) == authority(host_header);
}

}  // namespace kerf::web
