// Kerf's own STag detector (Benligiray et al. 2019; written from the marker
// facts in ../shared/docs/stag.md, no code copied):
//   1. candidate quads from an adaptive threshold (quad_candidates.h);
//   2. sub-pixel corners by edge-line fitting (quad_refine.h);
//   3. homography from the corners, 48 dots sampled and thresholded against
//      local black/white references (stag_reader.h);
//   4. best match over all ids x 4 rotations with a margin against the
//      runner-up (stag_code_matcher.h); the rotation sets corner 0;
//   5. optionally the homography is refined with the inner disc's ellipse
//      (stag_disc_refine.h).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "server/markers/marker_detector.h"
#include "server/markers/quad_refine.h"
#include "server/markers/stag_code_matcher.h"

namespace kerf {

class StagDetector : public MarkerDetector {
 public:
  // `options.family` must be stag-hd<n>; the codebook is read here.
  static Status Create(const MarkerDetectorOptions& options,
                       std::unique_ptr<StagDetector>* detector);
  // With a codebook already in memory (tests, benchmarks).
  StagDetector(const MarkerDetectorOptions& options, const StagCodebook& codebook);

  const std::string& family() const override { return family_; }
  std::vector<MarkerDetection> Detect(const cv::Mat& image) override;

  // Statistics of the last Detect(): candidates found, refined, decoded.
  struct Counts {
    int candidates = 0;
    int refined = 0;
    int decoded = 0;
    int soft_decoded = 0;      // of which accepted only by the soft decision
    int skipped_inside = 0;    // candidates skipped: centred inside an accepted marker
    int isolated_refined = 0;  // decoded markers refit from their isolated edges
    int occluded = 0;          // decoded markers dropped: a corner is hidden
  };
  const Counts& last_counts() const { return counts_; }

 private:
  MarkerDetectorOptions options_;
  std::string family_;
  int max_hamming_ = 5;
  StagCodeMatcher matcher_;
  QuadRefineOptions refine_options_;
  cv::Mat scratch_;
  cv::Mat patch_;
  Counts counts_;
};

}  // namespace kerf
