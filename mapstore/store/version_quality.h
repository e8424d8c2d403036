// Which stored version of a beam is current. A new version replaces the
// current one only when it is at least as good by four measures, so that a
// sweep thinned by a busy machine, a partial re-map or a map whose mesh
// failed never silently replaces a complete one:
//   - tags: the new map has at least `min_tag_fraction` of the current's tags;
//   - coverage: it contains at least `min_coverage` of the current's tag ids
//     (the same beam seen as far along and on as many faces);
//   - reconstruction: if the current version has a mesh, the new one has one;
//   - residuals: its map-wide corner reprojection RMS is at most
//     max(max_residual_factor x current, current + residual_slack_px), when
//     both versions recorded one (maps from images do, imports do not).
// A request may say otherwise (CurrentPolicy::kReplace: always current,
// kKeep: never); the decision, its reason and the numbers go back to the
// caller (AddVersionResult) and into the reply. docs/formats.md, "Which
// version is current".
#pragma once

#include <string>
#include <vector>

#include "server/core/status.h"

namespace kerf {

// The measures of one version (VersionInfo::num_markers, has_mesh and
// residual_rms_px, recorded in its meta.json).
struct VersionQuality {
  int tags = 0;
  // Corner reprojection RMS over every marker observation of every keyframe
  // after the global BA (CheckMapResiduals); < 0: not measured (a map without
  // keyframes, e.g. an imported TSLAM map).
  double residual_rms_px = -1.0;
  bool reconstructed = false;  // the version has a mesh
};

enum class CurrentPolicy {
  kIfNotWorse,  // current when at least as good as the current version (default)
  kReplace,     // current whatever it is (`kerf maps add --replace`, a request's replace flag)
  kKeep,        // stored as history; the current version stays (`--no-current`)
};

// "if-not-worse", "replace", "keep".
const char* ToString(CurrentPolicy policy);

struct CurrentPolicyOptions {
  double min_tag_fraction = 0.98;  // of the current version's tag count
  double min_coverage = 0.98;      // fraction of the current version's tag ids
  double max_residual_factor = 1.5;
  double residual_slack_px = 0.1;  // pixels; small RMS values differ by noise

  Status Check() const;
};

struct CurrentDecision {
  bool make_current = false;
  // Of the current version's tag ids, the fraction the new version has (1
  // when there is no current version).
  double coverage = 1.0;
  // One sentence with the numbers: "v2 is current: 206 tags (v1: 206), ..."
  // or "v1 stays current: v2 has 96 tags (v1: 206, needs 202), ...".
  std::string reason;
};

// `current_version` 0: the beam has no version yet (the new one is current).
// Tag id lists must be sorted.
CurrentDecision DecideCurrent(CurrentPolicy policy, const CurrentPolicyOptions& options,
                              int new_version, const VersionQuality& candidate,
                              const std::vector<int>& candidate_ids, int current_version,
                              const VersionQuality& current, const std::vector<int>& current_ids);

}  // namespace kerf
