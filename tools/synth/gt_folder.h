// A rendered sequence with exact ground truth, read back from its folder:
// `kerf synth`'s output (docs/synth.md) or the independent renderer's
// (../shared/data/independent/*: gt_markers.json, `markers` lines with
// `visible_fraction`, JPEG frames). Benchmarks and tests that measure
// detection and mapping against the truth read both through this.
//
//   GtFolder seq;
//   KERF_RETURN_IF_ERROR(ReadGtFolder("../shared/data/independent/slow-sweep", &seq));
//   for (const GtFrame& f : seq.frames) cv::imread(seq.FramePath(f.frame), ...);
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "mapstore/beam_map.h"
#include "server/core/camera.h"
#include "server/core/status.h"

namespace kerf::synth {

struct GtTag {
  int id = -1;
  // Raw (distorted) image pixels, OpenCV convention, 0 TL, 1 TR, 2 BR, 3 BL.
  std::array<Eigen::Vector2d, 4> corners;
  double visible = 1.0;  // share of the square that can be seen
};

struct GtFrame {
  int64_t frame = 0;       // file number (frames/NNNNNN.*)
  double timestamp = 0.0;  // seconds (the file's, or frame / fps when absent)
  std::vector<GtTag> tags;
};

struct GtFolder {
  std::string dir;
  Camera camera;
  std::string family;
  double tag_size = 0.0;           // metres
  std::vector<MapMarker> markers;  // true corners (and pose) in the beam frame
  std::vector<GtFrame> frames;     // gt_corners.jsonl, in file order
  std::string frame_extension;     // ".png" or ".jpg"

  // frames/NNNNNN<extension>.
  std::string FramePath(int64_t frame) const;
  // The true marker by id, or nullptr.
  const MapMarker* Marker(int id) const;
};

// Reads calib.yml, gt_markers.json (or gt_markers.yml), gt_corners.jsonl and
// finds the frames' extension. Errors name the file and line.
Status ReadGtFolder(const std::string& dir, GtFolder* folder);

// T_beam_marker from four corners (x along c1 - c0, y along c0 - c3, z out).
Rigid3d MarkerPoseFromCorners(const std::array<Eigen::Vector3d, 4>& corners);

}  // namespace kerf::synth
