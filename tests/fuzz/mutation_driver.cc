// main() for a fuzz target when it is not linked with libFuzzer (the default
// GCC build, what `make test` runs): every corpus input is replayed, then
// random mutations of them run until -max_total_time or -runs. No coverage
// guidance (that is libFuzzer's, the `fuzz` preset); what it catches in a
// bounded CI run are crashes, uncaught exceptions, hangs and broken
// invariants on inputs near the corpus, and every regression input kept in
// the corpus. Takes libFuzzer's flag syntax so one ctest command line fits
// both mains:
//
//   fuzz_kmap -max_total_time=10 -timeout=10 -rss_limit_mb=3072 [-seed=N]
//             [-runs=N] [-max_len=N] [-artifact_prefix=DIR/] CORPUS_DIR...
//
// A crash, abort or timeout writes the input to <artifact_prefix>crash-<pid>
// (replay it: fuzz_kmap FILE) and exits non-zero.
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <fcntl.h>
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace {

struct Flags {
  double max_total_time = 10.0;  // seconds of mutation after the replay
  int64_t runs = -1;             // mutated runs, -1 = until the time is up
  uint64_t seed = 0;             // 0 = from the clock
  size_t max_len = 1 << 20;      // bytes per input
  int timeout = 10;              // seconds per input
  int64_t rss_limit_mb = 3072;   // address-space limit, MiB (allocations beyond fail)
  std::string artifact_prefix = "./";
  std::vector<std::string> inputs;  // corpus folders or files
};

// The input being run, for the signal handlers (written before each run).
const uint8_t* g_data = nullptr;
size_t g_size = 0;
char g_artifact[4096] = "./crash";

void WriteAll(int fd, const void* p, size_t n) {
  const char* c = static_cast<const char*>(p);
  while (n > 0) {
    const ssize_t w = ::write(fd, c, n);
    if (w <= 0) return;
    c += w;
    n -= static_cast<size_t>(w);
  }
}

void SaveInputAndReport(const char* what) {
  const int fd = ::open(g_artifact, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd >= 0) {
    WriteAll(fd, g_data, g_size);
    ::close(fd);
  }
  const char* prefix = "\n==kerf-fuzz== ";
  WriteAll(2, prefix, std::strlen(prefix));
  WriteAll(2, what, std::strlen(what));
  const char* saved = " on the input saved as ";
  WriteAll(2, saved, std::strlen(saved));
  WriteAll(2, g_artifact, std::strlen(g_artifact));
  WriteAll(2, "\n", 1);
}

void OnFatalSignal(int sig) {
  SaveInputAndReport(sig == SIGABRT ? "abort (uncaught exception or broken invariant)"
                                    : "fatal signal (crash)");
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

void OnTimeout(int) {
  SaveInputAndReport("timeout (one input ran longer than -timeout)");
  ::_exit(70);
}

bool ParseFlag(const std::string& arg, const char* name, std::string* value) {
  const std::string prefix = std::string("-") + name + "=";
  if (arg.rfind(prefix, 0) != 0) return false;
  *value = arg.substr(prefix.size());
  return true;
}

Flags ParseFlags(int argc, char** argv) {
  Flags f;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    std::string v;
    if (ParseFlag(arg, "max_total_time", &v)) {
      f.max_total_time = std::stod(v);
    } else if (ParseFlag(arg, "runs", &v)) {
      f.runs = std::stoll(v);
    } else if (ParseFlag(arg, "seed", &v)) {
      f.seed = std::stoull(v);
    } else if (ParseFlag(arg, "max_len", &v)) {
      f.max_len = std::stoull(v);
    } else if (ParseFlag(arg, "timeout", &v)) {
      f.timeout = std::stoi(v);
    } else if (ParseFlag(arg, "rss_limit_mb", &v)) {
      f.rss_limit_mb = std::stoll(v);
    } else if (ParseFlag(arg, "artifact_prefix", &v)) {
      f.artifact_prefix = v;
    } else if (!arg.empty() && arg[0] == '-') {
      std::fprintf(stderr, "kerf-fuzz: ignoring the libFuzzer flag %s\n", arg.c_str());
    } else {
      f.inputs.push_back(arg);
    }
  }
  return f;
}

std::vector<std::string> LoadCorpus(const Flags& flags) {
  namespace fs = std::filesystem;
  std::vector<fs::path> files;
  for (const std::string& input : flags.inputs) {
    std::error_code ec;
    if (fs::is_directory(input, ec)) {
      for (const auto& e : fs::recursive_directory_iterator(input, ec)) {
        if (e.is_regular_file(ec)) files.push_back(e.path());
      }
    } else if (fs::is_regular_file(input, ec)) {
      files.push_back(input);
    }
  }
  std::sort(files.begin(), files.end());
  std::vector<std::string> corpus;
  for (const fs::path& p : files) {
    std::ifstream in(p, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (bytes.size() > flags.max_len) bytes.resize(flags.max_len);
    corpus.push_back(std::move(bytes));
  }
  if (corpus.empty()) corpus.emplace_back();
  return corpus;
}

// Tokens that break parsers: numbers at the edges, non-numbers, structure.
const char* const kTokens[] = {
    "0",    "-1",   "1e308", "-1e308",     "1e9",         "4294967296",  "99999999999999999999",
    "nan",  ".nan", "NaN",   ".inf",       "-.inf",       "inf",         "1e-320",
    "null", "true", "[]",    "{}",         "\"\"",        ":",           ",",
    "\n",   " ",    "-",     "[",          "{",           "%YAML:1.0\n", "!!opencv-matrix",
    "\xff", "\t",   "60000", "2147483647", "-2147483648", "0x7fffffff",  "1.0e+400",
};

class Mutator {
 public:
  Mutator(uint64_t seed, size_t max_len, const std::vector<std::string>* corpus)
      : rng_(seed), max_len_(max_len), corpus_(corpus) {}

  std::string Mutate(std::string s) {
    const int n = 1 + static_cast<int>(Below(5));
    for (int i = 0; i < n; ++i) MutateOnce(&s);
    if (s.size() > max_len_) s.resize(max_len_);
    return s;
  }

 private:
  uint64_t Below(uint64_t n) { return n == 0 ? 0 : rng_() % n; }
  size_t Pos(const std::string& s) { return static_cast<size_t>(Below(s.size() + 1)); }

  void MutateOnce(std::string* s) {
    switch (Below(11)) {
      case 0:  // flip a bit
        if (!s->empty()) (*s)[Below(s->size())] ^= static_cast<char>(1u << Below(8));
        break;
      case 1:  // a random byte
        if (!s->empty()) (*s)[Below(s->size())] = static_cast<char>(Below(256));
        break;
      case 2: {  // insert random bytes
        std::string bytes(1 + Below(8), '\0');
        for (char& c : bytes) c = static_cast<char>(Below(256));
        s->insert(Pos(*s), bytes);
        break;
      }
      case 3:  // erase a range
        if (!s->empty()) {
          const size_t at = Below(s->size());
          s->erase(at, 1 + Below(16));
        }
        break;
      case 4:  // duplicate a range elsewhere
        if (!s->empty()) {
          const size_t at = Below(s->size());
          const std::string chunk = s->substr(at, 1 + Below(64));
          s->insert(Pos(*s), chunk);
        }
        break;
      case 5: {  // an integer at the edges, little- or big-endian
        static const uint64_t kValues[] = {0,          1,          0xFF,  0xFFFF,     0x7FFFFFFF,
                                           0x80000000, 0xFFFFFFFF, 60000, 1ull << 40, ~0ull};
        const uint64_t v = kValues[Below(std::size(kValues))];
        const size_t width = size_t{1} << Below(4);  // 1, 2, 4, 8 bytes
        if (s->size() < width) break;
        const size_t at = Below(s->size() - width + 1);
        const bool big = Below(2) == 0;
        for (size_t k = 0; k < width; ++k) {
          const size_t shift = 8 * (big ? width - 1 - k : k);
          (*s)[at + k] = static_cast<char>((v >> shift) & 0xFF);
        }
        break;
      }
      case 6:  // insert a token
        s->insert(Pos(*s), kTokens[Below(std::size(kTokens))]);
        break;
      case 7: {  // replace a number in the text by a token
        std::vector<size_t> starts;
        for (size_t i = 0; i < s->size(); ++i) {
          const bool digit = std::isdigit(static_cast<unsigned char>((*s)[i]));
          if (digit && (i == 0 || !std::isdigit(static_cast<unsigned char>((*s)[i - 1])))) {
            starts.push_back(i);
          }
        }
        if (starts.empty()) break;
        const size_t at = starts[Below(starts.size())];
        size_t end = at;
        while (end < s->size() && (std::isdigit(static_cast<unsigned char>((*s)[end])) ||
                                   (*s)[end] == '.' || (*s)[end] == 'e' || (*s)[end] == '-')) {
          ++end;
        }
        s->replace(at, end - at, kTokens[Below(std::size(kTokens))]);
        break;
      }
      case 8: {  // splice with another input
        const std::string& other = (*corpus_)[Below(corpus_->size())];
        *s = s->substr(0, Pos(*s)) + other.substr(Below(other.size() + 1));
        break;
      }
      case 9:  // truncate
        s->resize(Pos(*s));
        break;
      default: {  // copy a line (or a chunk) from another input
        const std::string& other = (*corpus_)[Below(corpus_->size())];
        if (other.empty()) break;
        const size_t at = Below(other.size());
        size_t end = other.find('\n', at);
        if (end == std::string::npos || end - at > 256) end = std::min(other.size(), at + 64);
        s->insert(Pos(*s), other.substr(at, end - at + 1));
        break;
      }
    }
  }

  std::mt19937_64 rng_;
  size_t max_len_;
  const std::vector<std::string>* corpus_;
};

}  // namespace

int main(int argc, char** argv) {
  Flags flags = ParseFlags(argc, argv);
  if (flags.seed == 0) {
    flags.seed = static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count() ^
                                       (uint64_t(::getpid()) << 32));
  }
  std::snprintf(g_artifact, sizeof(g_artifact), "%scrash-%d", flags.artifact_prefix.c_str(),
                static_cast<int>(::getpid()));
  if (flags.rss_limit_mb > 0) {
    const rlim_t bytes = static_cast<rlim_t>(flags.rss_limit_mb) << 20;
    const rlimit limit{bytes, bytes};
    ::setrlimit(RLIMIT_AS, &limit);
  }
  for (int sig : {SIGSEGV, SIGABRT, SIGBUS, SIGFPE, SIGILL}) ::signal(sig, OnFatalSignal);
  ::signal(SIGALRM, OnTimeout);

  const std::vector<std::string> corpus = LoadCorpus(flags);
  auto run_bounded = [&](const std::string& input) {
    ::alarm(static_cast<unsigned>(flags.timeout));
    g_data = reinterpret_cast<const uint8_t*>(input.data());
    g_size = input.size();
    LLVMFuzzerTestOneInput(g_data, g_size);
    ::alarm(0);
  };
  const auto start = std::chrono::steady_clock::now();
  for (const std::string& input : corpus) run_bounded(input);
  const double replay_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  Mutator mutator(flags.seed, flags.max_len, &corpus);
  std::mt19937_64 pick(flags.seed ^ 0x9E3779B97F4A7C15ull);
  int64_t runs = 0;
  const auto deadline = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                    std::chrono::duration<double>(flags.max_total_time));
  while ((flags.runs < 0 || runs < flags.runs) &&
         (flags.runs >= 0 || std::chrono::steady_clock::now() < deadline)) {
    run_bounded(mutator.Mutate(corpus[pick() % corpus.size()]));
    ++runs;
  }
  const double total_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf(
      "kerf-fuzz: %zu corpus inputs replayed (%.2f s), %lld mutated inputs in %.1f s "
      "(%.0f/s), seed %llu: no crash, hang or broken invariant\n",
      corpus.size(), replay_s, static_cast<long long>(runs), total_s,
      runs / std::max(total_s - replay_s, 1e-9), static_cast<unsigned long long>(flags.seed));
  return 0;
}
