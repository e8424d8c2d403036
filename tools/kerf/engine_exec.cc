#include "tools/kerf/engine_exec.h"

#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace kerf::cli {
namespace {

std::string ExecutableFolder() {
  char path[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", path, sizeof(path) - 1);
  if (n <= 0) return "";
  path[n] = '\0';
  std::string p(path);
  const size_t slash = p.rfind('/');
  return slash == std::string::npos ? "" : p.substr(0, slash);
}

bool Executable(const std::string& path) { return access(path.c_str(), X_OK) == 0; }

}  // namespace

std::string FindEngine() {
  if (const char* env = std::getenv("KERF_ENGINE"); env != nullptr && *env != '\0') return env;
  const std::string folder = ExecutableFolder();
  if (folder.empty()) return "";
  for (const std::string& candidate :
       {folder + "/kerf-engine", folder + "/" + KERF_ENGINE_RELATIVE}) {
    if (Executable(candidate)) return candidate;
  }
  return "";
}

int ExecEngine(int argc, char** argv) {
  const std::string engine = FindEngine();
  if (engine.empty()) {
    std::fprintf(stderr,
                 "kerf: '%s' needs kerf-engine, which is not beside kerf or in %s relative to "
                 "it; set KERF_ENGINE to its path\n",
                 argv[1], KERF_ENGINE_RELATIVE);
    return 127;
  }
  std::vector<char*> args(argv, argv + argc);
  args[0] = const_cast<char*>(engine.c_str());
  args.push_back(nullptr);
  execv(engine.c_str(), args.data());
  std::fprintf(stderr, "kerf: cannot run %s: %s\n", engine.c_str(), std::strerror(errno));
  return 127;
}

}  // namespace kerf::cli
