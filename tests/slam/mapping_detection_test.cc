// ROI detection for mapping sweeps (server/slam/mapping_detection.h) on a
// rendered 30 fps sweep of the workshop beam: against full-frame detection
// of the same frames and the renderer's exact corners, it must find the same
// tags (minus, at most, tags that entered the view since the last full
// search) with the same corners, while searching the whole image on only
// about a third of the frames.
#include "server/slam/mapping_detection.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <vector>

#include "tools/synth/scene.h"
#include "tools/synth/sequence.h"

namespace kerf {
namespace {

TEST(MappingDetection, FindsWhatTheFullSearchFindsOnAThirdOfTheFullSearches) {
  synth::Scene scene;
  ASSERT_TRUE(synth::BuiltinScene("workshop-mapping", &scene).ok());
  scene.beam_size.x() = 0.6;
  scene.trajectory.frames = 300;  // 10 s over the beam at 30 fps
  scene.trajectory.passes = 2;
  synth::SequenceOptions window;
  window.first_frame = 40;
  window.max_frames = 45;  // 1.5 s of consecutive frames
  MarkerDetectorOptions detector_options;
  detector_options.family = scene.tags.family;
  detector_options.camera = scene.camera;
  std::unique_ptr<MarkerDetector> full_detector, roi_detector;
  ASSERT_TRUE(CreateMarkerDetector(detector_options, &full_detector).ok());
  ASSERT_TRUE(CreateMarkerDetector(detector_options, &roi_detector).ok());
  MappingDetection detection(roi_detector.get(), MappingDetectionOptions());

  int full_found = 0, roi_found = 0, roi_extra = 0;
  double worst_corner_shift = 0, squared_truth_error = 0;
  int truth_corners = 0;
  const Status r = synth::RenderSequence(scene, window, [&](const synth::RenderedFrame& f) {
    const std::vector<MarkerDetection> full = full_detector->Detect(f.image);
    const std::vector<MarkerDetection> roi = detection.Detect(f.image);
    std::map<int, const MarkerDetection*> by_id;
    for (const MarkerDetection& d : full) by_id[d.id] = &d;
    std::map<int, const synth::TagGroundTruth*> truth;
    for (const synth::TagGroundTruth& t : f.gt.tags) truth[t.id] = &t;
    full_found += int(full.size());
    for (const MarkerDetection& d : roi) {
      EXPECT_TRUE(truth.count(d.id)) << "frame " << f.gt.index << ": wrong id " << d.id;
      auto it = by_id.find(d.id);
      if (it == by_id.end()) {
        ++roi_extra;
        continue;
      }
      ++roi_found;
      for (int c = 0; c < 4; ++c) {
        worst_corner_shift =
            std::max(worst_corner_shift, (d.corners[c] - it->second->corners[c]).norm());
        if (truth.count(d.id)) {
          squared_truth_error += (d.corners[c] - truth[d.id]->corners[c]).squaredNorm();
          ++truth_corners;
        }
      }
    }
    return Status::Ok();
  });
  ASSERT_TRUE(r.ok()) << r.message();
  const MappingDetectionStats& stats = detection.stats();
  std::printf(
      "%lld frames, %lld searched in full (%lld retries); full search found %d tags, "
      "ROI search %d of them (+%d), worst corner shift %.3f px, corner RMS vs truth %.3f px\n",
      (long long)stats.frames, (long long)stats.full_frames, (long long)stats.retried_frames,
      full_found, roi_found, roi_extra, worst_corner_shift,
      std::sqrt(squared_truth_error / std::max(1, truth_corners)));
  ASSERT_GT(full_found, 45 * 10);  // a tag-rich view: >= 10 tags a frame
  EXPECT_EQ(stats.frames, 45);
  EXPECT_LE(stats.full_frames, 45 / 3 + 5);
  // Tags entering between full searches are the only ones the ROI misses.
  EXPECT_GE(roi_found, 0.95 * full_found);
  // The same detector on a crop: the same corners, up to the refinement
  // window meeting the crop's edge.
  EXPECT_LT(worst_corner_shift, 0.5);
  // And as accurate as the detector is on these frames (~0.1 px).
  EXPECT_LT(std::sqrt(squared_truth_error / truth_corners), 0.25);
}

}  // namespace
}  // namespace kerf
