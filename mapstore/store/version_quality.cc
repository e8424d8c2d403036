#include "mapstore/store/version_quality.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>

namespace kerf {
namespace {

std::string Fixed(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  return buffer;
}

// (Not "v" + std::to_string(): GCC 12 warns -Wrestrict inside that operator+.)
std::string V(int version) {
  std::string out = std::to_string(version);
  out.insert(out.begin(), 'v');
  return out;
}

std::string Mesh(bool reconstructed) { return reconstructed ? "a mesh" : "no mesh"; }

}  // namespace

const char* ToString(CurrentPolicy policy) {
  switch (policy) {
    case CurrentPolicy::kIfNotWorse:
      return "if-not-worse";
    case CurrentPolicy::kReplace:
      return "replace";
    case CurrentPolicy::kKeep:
      return "keep";
  }
  return "unknown";
}

Status CurrentPolicyOptions::Check() const {
  if (!(min_tag_fraction >= 0.0 && min_tag_fraction <= 1.0)) {
    return Status::Error("min_tag_fraction must be in [0, 1]");
  }
  if (!(min_coverage >= 0.0 && min_coverage <= 1.0)) {
    return Status::Error("min_coverage must be in [0, 1]");
  }
  if (!(max_residual_factor >= 1.0 && std::isfinite(max_residual_factor))) {
    return Status::Error("max_residual_factor must be finite and >= 1");
  }
  if (!(residual_slack_px >= 0.0 && std::isfinite(residual_slack_px))) {
    return Status::Error("residual_slack_px must be finite and >= 0");
  }
  return Status::Ok();
}

CurrentDecision DecideCurrent(CurrentPolicy policy, const CurrentPolicyOptions& options,
                              int new_version, const VersionQuality& candidate,
                              const std::vector<int>& candidate_ids, int current_version,
                              const VersionQuality& current, const std::vector<int>& current_ids) {
  CurrentDecision d;
  if (current_version == 0) {
    d.make_current = true;
    d.reason = V(new_version) + " is current: the beam's first version (" +
               std::to_string(candidate.tags) + " tags, " + Mesh(candidate.reconstructed) + ")";
    return d;
  }
  std::vector<int> shared;
  std::set_intersection(candidate_ids.begin(), candidate_ids.end(), current_ids.begin(),
                        current_ids.end(), std::back_inserter(shared));
  d.coverage = current_ids.empty() ? 1.0 : double(shared.size()) / double(current_ids.size());

  // Every measure, as "what it is (what the current one has)", and the
  // ones that fail on their own.
  const std::string cur = V(current_version);
  std::vector<std::string> measures, worse;
  const int min_tags = static_cast<int>(std::ceil(options.min_tag_fraction * current.tags - 1e-9));
  measures.push_back(std::to_string(candidate.tags) + " tags (" + cur + ": " +
                     std::to_string(current.tags) + ")");
  if (candidate.tags < min_tags) {
    worse.push_back(std::to_string(candidate.tags) + " tags, fewer than " +
                    std::to_string(min_tags) + " (" + Fixed(100.0 * options.min_tag_fraction, 0) +
                    " % of " + cur + "'s " + std::to_string(current.tags) + ")");
  }
  const std::string coverage = Fixed(100.0 * d.coverage, 1) + " %";
  measures.push_back("covers " + coverage + " of " + cur + "'s tag ids");
  if (d.coverage + 1e-12 < options.min_coverage) {
    worse.push_back("it covers " + coverage + " of " + cur + "'s tag ids (" +
                    std::to_string(shared.size()) + " of " + std::to_string(current_ids.size()) +
                    "; needs " + Fixed(100.0 * options.min_coverage, 0) + " %)");
  }
  measures.push_back(Mesh(candidate.reconstructed) + " (" + cur + ": " +
                     Mesh(current.reconstructed) + ")");
  if (current.reconstructed && !candidate.reconstructed) {
    worse.push_back("its mesh could not be reconstructed and " + cur + " has one");
  }
  if (candidate.residual_rms_px >= 0.0 && current.residual_rms_px >= 0.0) {
    const double limit = std::max(options.max_residual_factor * current.residual_rms_px,
                                  current.residual_rms_px + options.residual_slack_px);
    measures.push_back("residual RMS " + Fixed(candidate.residual_rms_px, 3) + " px (" + cur +
                       ": " + Fixed(current.residual_rms_px, 3) + " px)");
    if (candidate.residual_rms_px > limit) {
      worse.push_back("its residual RMS " + Fixed(candidate.residual_rms_px, 3) + " px exceeds " +
                      Fixed(limit, 3) + " px (" + cur + ": " + Fixed(current.residual_rms_px, 3) +
                      " px)");
    }
  } else {
    measures.push_back(std::string("residuals not compared (") +
                       (candidate.residual_rms_px < 0.0 ? V(new_version) : cur) +
                       " has none recorded)");
  }
  auto join = [](const std::vector<std::string>& parts) {
    std::string out;
    for (const std::string& p : parts) out += (out.empty() ? "" : ", ") + p;
    return out;
  };

  switch (policy) {
    case CurrentPolicy::kKeep:
      d.make_current = false;
      d.reason = cur + " stays current as requested; " + V(new_version) + ": " + join(measures);
      return d;
    case CurrentPolicy::kReplace:
      d.make_current = true;
      d.reason =
          V(new_version) + " is current as requested (replace)" +
          (worse.empty() ? ""
                         : std::string(" although it is worse than ") + cur + ": " + join(worse)) +
          "; " + join(measures);
      return d;
    case CurrentPolicy::kIfNotWorse:
      break;
  }
  d.make_current = worse.empty();
  if (d.make_current) {
    d.reason =
        V(new_version) + " is current: at least as good as " + cur + " (" + join(measures) + ")";
  } else {
    d.reason = cur + " stays current: " + V(new_version) + " is worse: " + join(worse) + " (" +
               join(measures) + "); stored as history, replace to make it current anyway";
  }
  return d;
}

}  // namespace kerf
