// The in-memory beam map: what mapping produces and tracking, reconstruction
// and the store consume. Everything in metres, in the beam's own frame.
// Serialised by mapstore/map_file.h (Protobuf, `.kmap`).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "server/core/camera.h"
#include "server/core/geometry.h"

namespace kerf {

struct MapMarker {
  int id = -1;
  Rigid3d T_beam_marker = Rigid3d::Identity();
  // Corners in the beam frame, order 0 TL, 1 TR, 2 BR, 3 BL (marker frame
  // (−s/2, s/2), (s/2, s/2), (s/2, −s/2), (−s/2, −s/2)).
  std::array<Eigen::Vector3d, 4> corners;
};

struct MarkerObservation {
  int marker_id = -1;
  std::array<Eigen::Vector2d, 4> corners;  // raw image pixels
};

// A keyframe's view of one keypoint (BeamMap::keypoints): what the hybrid
// bundle adjustment of a saved map needs.
struct KeypointObservation {
  int keypoint = -1;                                // index into BeamMap::keypoints
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // raw image pixels
  int octave = 0;                                   // ORB level: sigma 1.2^octave px
};

struct Keyframe {
  int64_t frame_index = 0;
  double timestamp = 0.0;  // Unix seconds, mid-exposure
  Rigid3d T_beam_camera = Rigid3d::Identity();
  std::vector<MarkerObservation> observations;
  std::vector<KeypointObservation> keypoint_observations;
};

struct Keypoint {
  Eigen::Vector3d position_beam = Eigen::Vector3d::Zero();
  std::vector<uint8_t> descriptor;  // ORB, 32 bytes
};

struct BeamMap {
  std::string beam_id;
  std::string family = "stag-hd11";
  double tag_size = 0.020;  // metres, the side of the detected square
  std::vector<MapMarker> markers;
  std::vector<Keyframe> keyframes;
  std::vector<Keypoint> keypoints;
  Camera camera;             // calibration the keyframes were observed with
  int64_t created_unix = 0;  // seconds
  std::string software_version;
};

// Corners of a square marker of side `size` at pose T_beam_marker, in the
// order above.
std::array<Eigen::Vector3d, 4> MarkerCorners(const Rigid3d& T_beam_marker, double size);

// The inverse, for corners known without a pose (ground truth, other tools'
// maps): x along the top and bottom edges, y up the sides, z out of the
// face, origin at the centre.
Rigid3d MarkerPoseFromCorners(const std::array<Eigen::Vector3d, 4>& corners);

}  // namespace kerf
