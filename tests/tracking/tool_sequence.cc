#include "tests/tracking/tool_sequence.h"

#include <cmath>
#include <numbers>
#include <random>

#include "server/slam/synthetic_scene.h"

namespace kerf::testing {
namespace {

Rigid3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
               const Eigen::Vector3d& x_hint) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = x_hint - x_hint.dot(z) * z;
  x.normalize();
  Rigid3d T = Rigid3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = eye;
  return T;
}

}  // namespace

bool ProjectCorners(const Camera& camera, const Rigid3d& T_camera_beam,
                    const std::array<Eigen::Vector3d, 4>& corners_beam,
                    std::array<Eigen::Vector2d, 4>* pixels) {
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d p = T_camera_beam * corners_beam[i];
    if (p.z() <= 1e-3) return false;
    double px[2];
    if (!ProjectWithModel(camera.model, camera.params.data(), p.data(), px)) return false;
    (*pixels)[i] = Eigen::Vector2d(px[0], px[1]);
    // Beyond the lens model's monotonic range far-off points fold back into
    // the image; a real lens never shows them there.
    Eigen::Vector2d n;
    if (!camera.Undistort((*pixels)[i], &n) || (n - p.head<2>() / p.z()).norm() > 1e-6) {
      return false;
    }
  }
  return true;
}

Camera RunCamLikeCamera() {
  return Camera::Pinhole(1280, 720, 561.797, 561.460, 643.494, 344.306,
                         {-0.247763, 0.0745897, 0.000200104, 0.000234762, -0.0105101});
}

Camera FisheyeCamera() {
  return Camera::Fisheye(1280, 720, 420.0, 420.0, 640.0, 360.0, {0.02, -0.01, 0.003, -0.0005});
}

BeamMap SyntheticBeamMap(const std::string& family) {
  BeamMap map;
  map.beam_id = "synthetic-beam";
  map.family = family;
  map.tag_size = 0.020;
  SyntheticBeamOptions beam;
  beam.tag_size = map.tag_size;
  map.markers = MakeSyntheticBeam(beam);
  map.camera = RunCamLikeCamera();
  return map;
}

std::vector<ToolFrame> SimulateToolSequence(const ToolSequenceOptions& o, const Camera& camera,
                                            const std::vector<MapMarker>& markers) {
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const double cos_max = std::cos(o.max_view_angle_deg * std::numbers::pi / 180.0);
  const double top = o.beam_height / 2;
  std::vector<ToolFrame> frames;
  for (int i = 0; i < o.num_frames; ++i) {
    const double t = i / o.fps;
    const double s = o.num_frames > 1 ? double(i) / (o.num_frames - 1) : 0.0;
    // Smooth start and stop along the beam (the tool is guided by hand).
    const double ease = 0.5 - 0.5 * std::cos(std::numbers::pi * s);
    const double x = o.x_start + (o.x_end - o.x_start) * ease;
    const Eigen::Vector3d eye(x - o.look_ahead, -o.standoff_y, top + o.standoff_z);
    const Eigen::Vector3d target(x, 0.0, top);
    Rigid3d T_world_camera = LookAt(eye, target, Eigen::Vector3d::UnitX());
    // Slow wobble of the hand, fast vibration of the tool.
    const double w = o.wobble_deg * std::numbers::pi / 180.0;
    const Eigen::Matrix3d wobble =
        (Eigen::AngleAxisd(w * std::sin(2 * std::numbers::pi * 0.7 * t), Eigen::Vector3d::UnitX()) *
         Eigen::AngleAxisd(w * std::sin(2 * std::numbers::pi * 0.45 * t + 1.0),
                           Eigen::Vector3d::UnitY()))
            .toRotationMatrix();
    T_world_camera.linear() = T_world_camera.linear() * wobble;
    const double v = o.vibration_m * std::sin(2 * std::numbers::pi * o.vibration_hz * t);
    T_world_camera.translation() += Eigen::Vector3d(0.6 * v, 0.3 * v, v);

    const Rigid3d T_world_beam =
        (o.beam_move_frame >= 0 && i >= o.beam_move_frame) ? o.beam_moved : Rigid3d::Identity();
    ToolFrame f;
    f.frame_index = i;
    f.timestamp = o.start_time + t;
    f.T_beam_camera = T_world_beam.inverse() * T_world_camera;
    const Rigid3d T_camera_beam = f.T_beam_camera.inverse();
    const Eigen::Vector3d eye_beam = f.T_beam_camera.translation();
    for (const MapMarker& m : markers) {
      const Eigen::Vector3d to_camera = (eye_beam - m.T_beam_marker.translation()).normalized();
      if (to_camera.dot(m.T_beam_marker.linear().col(2)) < cos_max) continue;
      MarkerDetection d;
      d.family = o.family;
      d.id = m.id;
      if (!ProjectCorners(camera, T_camera_beam, m.corners, &d.corners)) continue;
      bool inside = true;
      for (const auto& c : d.corners) inside = inside && camera.InImage(c, 2.0);
      if (!inside) continue;
      if ((d.corners[0] - d.corners[1]).norm() < o.min_marker_pixels) continue;
      if (uniform(rng) < o.dropout) continue;
      for (auto& c : d.corners) c += o.pixel_noise * Eigen::Vector2d(noise(rng), noise(rng));
      d.quality = 1.0;
      f.detections.push_back(d);
    }
    frames.push_back(std::move(f));
  }
  return frames;
}

}  // namespace kerf::testing
