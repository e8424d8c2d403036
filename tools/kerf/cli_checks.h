// CLI11 validators for numbers that must mean something. CLI::PositiveNumber
// lets `nan` and `inf` through (issue #13: `--max-rms-px nan` tracked
// nothing without saying why, `--marker-size inf` printed infinite poses).
#pragma once

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdlib>
#include <string>

namespace kerf::cli {

// A finite number > 0.
inline CLI::Validator FinitePositive() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (end == text.c_str() || *end != '\0' || !std::isfinite(v) || !(v > 0.0)) {
          return "'" + text + "' is not a finite number > 0";
        }
        return "";
      },
      "FINITE > 0");
}

}  // namespace kerf::cli
