// Hands an engine command to `kerf-engine` (tools/kerf/main.cc says why).
#pragma once

#include <string>

namespace kerf::cli {

// Where kerf-engine is: $KERF_ENGINE if set, else beside this executable
// (the build tree), else KERF_ENGINE_RELATIVE from this executable's folder
// (installed: ../libexec/kerf/kerf-engine). Empty when none exists.
std::string FindEngine();

// execv's the engine with argv (argv[0] becomes its path). Returns only when
// that fails, with exit code 127 and a message naming what was tried.
int ExecEngine(int argc, char** argv);

}  // namespace kerf::cli
