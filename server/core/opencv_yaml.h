// A small reader for the block YAML that camera calibration files use:
// OpenCV FileStorage files (`%YAML:1.0`, `!!opencv-matrix` blocks), TSLAM's
// and UcoSLAM's files (the same, sometimes `key:value` without the space),
// ROS `camera_info` YAML (nested `rows/cols/data` maps) and Kalibr camchains
// (`cam0:` maps with flow lists and `- [..]` block sequences).
//
// Why not cv::FileStorage or yaml-cpp: OpenCV 4.6's parser hangs (an endless
// loop in FileStorage::Impl::open) or throws std::length_error on some
// malformed files (found by fuzzing; e.g. "%YAML:1.\n---i:1\nima-\n " never
// returns), OpenCV's `%YAML:1.0` directive and TSLAM's `key:value` are not
// YAML that yaml-cpp accepts, and both recurse without a depth limit. This
// reader makes one forward pass over the lines with nesting bounded by
// kMaxYamlDepth, so it always terminates and never exhausts the stack.
//
// Supported: block maps and sequences by indentation (a sequence may sit at
// its key's indentation, as PyYAML writes it), flow lists and maps spanning
// lines, plain and quoted scalars, tags (`!!opencv-matrix` is kept in
// `tag`), comments, one document (`---`, `...`), directives, a byte order
// mark. Block scalars (`|`, `>`) and anchors/aliases are read as kOther
// without their content (no calibration key uses them). Duplicate keys are
// errors.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "server/core/status.h"

namespace kerf {

constexpr int kMaxYamlDepth = 16;

struct YamlNode {
  enum class Kind { kNull, kScalar, kSequence, kMap, kOther };
  Kind kind = Kind::kNull;
  int line = 0;     // 1-based line where the node starts
  std::string tag;  // e.g. "!!opencv-matrix"; empty when untagged

  std::string scalar;  // kScalar, without quotes
  bool quoted = false;

  std::vector<YamlNode> items;                            // kSequence
  std::vector<std::pair<std::string, YamlNode>> entries;  // kMap, in file order

  // The value of `key` in a map, nullptr when absent (or not a map).
  const YamlNode* Find(const std::string& key) const;
  bool IsScalar() const { return kind == Kind::kScalar; }
};

// Parses the document into `root` (a kMap for every calibration file; an
// empty document gives kNull). Errors say "line N: what" (the caller adds
// the file name).
Status ParseOpenCvYaml(const std::string& text, YamlNode* root);

// A YAML number: decimal/scientific, or .nan / .inf / -.inf in any case.
// No hex, no "inf"/"nan" words, no trailing text.
bool ParseYamlNumber(const std::string& token, double* value);

}  // namespace kerf
