#include "server/slam/synthetic_scene.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

namespace kerf {
namespace {

// Marker frame on a face with outward normal `n`: x along the beam, z = n,
// y = z x x (so corner 0 is top-left when the beam's x runs to the right).
Rigid3d MarkerPoseOnFace(const Eigen::Vector3d& centre, const Eigen::Vector3d& n) {
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d y = n.cross(x);
  Rigid3d T = Rigid3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = n;
  T.translation() = centre;
  return T;
}

// Camera looking from `eye` at `target` with its image x axis as close as
// possible to `x_hint` (the beam runs across the landscape image), then rolled.
Rigid3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
               const Eigen::Vector3d& x_hint, double roll) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = x_hint - x_hint.dot(z) * z;
  if (x.norm() < 1e-6) x = z.unitOrthogonal();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  R = R * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Rigid3d T = Rigid3d::Identity();
  T.linear() = R;
  T.translation() = eye;
  return T;
}

}  // namespace

std::vector<MapMarker> MakeSyntheticBeam(const SyntheticBeamOptions& o) {
  struct Face {
    bool enabled;
    Eigen::Vector3d normal;
    double offset;  // distance of the face from the axis
  };
  const Face faces[] = {{o.face_top, Eigen::Vector3d::UnitZ(), o.height / 2},
                        {o.face_front, -Eigen::Vector3d::UnitY(), o.width / 2},
                        {o.face_back, Eigen::Vector3d::UnitY(), o.width / 2},
                        {o.face_bottom, -Eigen::Vector3d::UnitZ(), o.height / 2}};
  std::vector<MapMarker> markers;
  int id = o.first_id;
  const double stripe_length = (o.tags_per_stripe - 1) * o.tag_pitch + o.tag_size;
  for (const Face& face : faces) {
    if (!face.enabled) continue;
    for (double start = 0.01; start + stripe_length <= o.length - 0.01 + 1e-9;
         start += o.stripe_spacing) {
      if (o.ends_only_length > 0 && start > o.ends_only_length &&
          start + stripe_length < o.length - o.ends_only_length) {
        continue;
      }
      for (int k = 0; k < o.tags_per_stripe; ++k) {
        const double x = start + o.tag_size / 2 + k * o.tag_pitch;
        MapMarker m;
        m.id = id++;
        m.T_beam_marker =
            MarkerPoseOnFace(Eigen::Vector3d(x, 0, 0) + face.offset * face.normal, face.normal);
        m.corners = MarkerCorners(m.T_beam_marker, o.tag_size);
        markers.push_back(m);
      }
    }
  }
  return markers;
}

bool ProjectMarkerCorners(const Camera& camera, const Rigid3d& T_camera_beam,
                          const std::array<Eigen::Vector3d, 4>& corners_beam,
                          std::array<Eigen::Vector2d, 4>* pixels) {
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d p = T_camera_beam * corners_beam[i];
    if (p.z() <= 1e-3) return false;
    double px[2];
    if (!ProjectWithModel(camera.model, camera.params.data(), p.data(), px)) return false;
    if (!(px[0] >= 0.5 && px[1] >= 0.5 && px[0] < camera.width - 1.5 &&
          px[1] < camera.height - 1.5)) {
      return false;
    }
    (*pixels)[i] = Eigen::Vector2d(px[0], px[1]);
  }
  return true;
}

std::vector<SyntheticFrame> SimulateSweep(const SyntheticSweepOptions& o, const Camera& camera,
                                          const std::vector<MapMarker>& markers, double tag_size) {
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<SyntheticFrame> frames;
  const double x0 = o.x_begin;
  const double x1 = o.x_end;
  const double cos_max = std::cos(o.max_view_angle_deg * std::numbers::pi / 180.0);
  for (int i = 0; i < o.num_frames; ++i) {
    const double s = o.num_frames > 1 ? double(i) / (o.num_frames - 1) : 0.0;
    // Triangle wave along the beam for the passes, a slower arc around it.
    const double phase = s * o.passes;
    const double frac = phase - std::floor(phase);
    const int pass = std::min(int(phase), o.passes - 1);
    const double along = (pass % 2 == 0) ? frac : 1.0 - frac;
    const double x = x0 + (x1 - x0) * (s >= 1.0 ? (o.passes % 2 ? 1.0 : 0.0) : along);
    const double arc =
        (o.arc_start_deg + (o.arc_end_deg - o.arc_start_deg) * s) * std::numbers::pi / 180.0;
    // Angle 0 is the +z side, 90 deg the -y side.
    const Eigen::Vector3d radial(0.0, -std::sin(arc), std::cos(arc));
    const Eigen::Vector3d eye = Eigen::Vector3d(x, 0, 0) + o.distance * radial;
    const Eigen::Vector3d target(std::clamp(x, 0.0, o.beam_length) +
                                     o.look_jitter * std::sin(7.0 * s * 2 * std::numbers::pi),
                                 o.look_jitter * std::cos(5.0 * s * 2 * std::numbers::pi),
                                 o.look_jitter * std::sin(3.0 * s * 2 * std::numbers::pi));
    const double roll =
        o.roll_deg * std::numbers::pi / 180.0 * std::sin(4.0 * s * 2 * std::numbers::pi);
    SyntheticFrame f;
    f.frame_index = i;
    f.timestamp = o.start_time + i / o.fps;
    f.T_beam_camera = LookAt(eye, target, Eigen::Vector3d::UnitX(), roll);
    const Rigid3d T_camera_beam = f.T_beam_camera.inverse();
    for (const MapMarker& m : markers) {
      const Eigen::Vector3d centre = m.T_beam_marker.translation();
      const Eigen::Vector3d to_camera = (eye - centre).normalized();
      if (to_camera.dot(m.T_beam_marker.linear().col(2)) < cos_max) continue;
      MarkerObservation obs;
      obs.marker_id = m.id;
      const auto corners = MarkerCorners(m.T_beam_marker, tag_size);
      if (!ProjectMarkerCorners(camera, T_camera_beam, corners, &obs.corners)) continue;
      const double side = (obs.corners[0] - obs.corners[1]).norm();
      if (side < o.min_marker_pixels) continue;
      for (auto& c : obs.corners) c += o.pixel_noise * Eigen::Vector2d(noise(rng), noise(rng));
      f.observations.push_back(obs);
    }
    frames.push_back(std::move(f));
  }
  return frames;
}

}  // namespace kerf
