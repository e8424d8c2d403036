#include "tools/synth/scene_check.h"

#include <cmath>
#include <sstream>

namespace kerf::synth {
namespace {

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// Collects the first failure; later checks are no-ops once one failed.
class Checker {
 public:
  explicit Checker(std::string where) : where_(std::move(where)) {}

  void Finite(const std::string& field, double v) {
    if (!std::isfinite(v)) Fail(field, Num(v) + " is not a finite number");
  }
  void Finite(const std::string& field, const Eigen::Vector3d& v) {
    for (int i = 0; i < 3; ++i) Finite(field + "[" + std::to_string(i) + "]", v[i]);
  }
  // lo <= v <= hi (and finite).
  void Range(const std::string& field, double v, double lo, double hi, const std::string& unit) {
    Finite(field, v);
    if (v < lo || v > hi) {
      Fail(field, Num(v) + " is outside [" + Num(lo) + ", " + Num(hi) + "]" +
                      (unit.empty() ? "" : " " + unit));
    }
  }
  void AtMost(const std::string& field, double v, double hi, const std::string& what) {
    Finite(field, v);
    if (v > hi) Fail(field, Num(v) + " is more than " + Num(hi) + " " + what);
  }
  void Fail(const std::string& field, const std::string& message) {
    if (status_.ok()) status_ = Status::Error(where_ + ": " + field + ": " + message);
  }
  bool ok() const { return status_.ok(); }
  Status status() const { return status_; }

 private:
  std::string where_;
  Status status_;
};

void CheckBeam(const Scene& s, const SceneLimits& l, Checker* c) {
  c->Finite("beam.size", s.beam_size);
  c->Range("beam.size[0]", s.beam_size.x(), l.min_beam_dimension, l.max_beam_length, "m");
  c->Range("beam.size[1]", s.beam_size.y(), l.min_beam_dimension, l.max_beam_section, "m");
  c->Range("beam.size[2]", s.beam_size.z(), l.min_beam_dimension, l.max_beam_section, "m");
  const double extent = s.beam_size.maxCoeff();
  for (size_t i = 0; i < s.joints.size(); ++i) {
    const JointSpec& j = s.joints[i];
    const std::string f = "beam.joints[" + std::to_string(i) + "].";
    c->Range(f + "x", j.x, -extent, extent, "m (beam frame)");
    c->Range(f + "length", j.length, 0.0, 2 * extent, "m");
    c->Range(f + "depth", j.depth, 0.0, 2 * extent, "m");
    c->Range(f + "angle_deg", j.angle_deg, -89.0, 89.0, "degrees");
    c->Finite(f + "centre", j.centre);
    c->Finite(f + "size", j.size);
    c->Finite(f + "rotation_deg", j.rotation_deg);
    c->AtMost(f + "size", j.size.maxCoeff(), 4 * extent, "m (4 x the beam's largest side)");
    c->AtMost(f + "centre", j.centre.cwiseAbs().maxCoeff(), 2 * extent, "m from the beam centre");
    if (j.from_frame < 0) c->Fail(f + "from_frame", "must be >= 0");
  }
}

void CheckTags(const Scene& s, const SceneLimits& l, Checker* c) {
  const TagSpec& t = s.tags;
  c->Range("tags.size", t.size, l.min_tag_size, l.max_tag_size, "m");
  c->Range("tags.pitch", t.pitch, 0.0, s.beam_size.x(), "m (0 = from the family)");
  if (t.pitch > 0 && t.pitch < t.size)
    c->Fail("tags.pitch", "smaller than tags.size: tags overlap");
  if (t.first_id < 0) c->Fail("tags.first_id", "must be >= 0");
  c->Range("tags.curvature", t.curvature, -s.beam_size.y(), s.beam_size.y(),
           "m (at most the beam's width)");
  c->Range("tags.end_margin", t.end_margin, 0.0, s.beam_size.x() / 2, "m (half the beam)");
  for (size_t i = 0; i < t.x_ranges.size(); ++i) {
    const std::string f = "tags.x_ranges[" + std::to_string(i) + "]";
    c->Finite(f, t.x_ranges[i][0]);
    c->Finite(f, t.x_ranges[i][1]);
  }
  for (size_t i = 0; i < s.damage.size(); ++i) {
    const std::string f = "damage[" + std::to_string(i) + "].";
    if (s.damage[i].from_frame < 0) c->Fail(f + "from_frame", "must be >= 0");
    for (int id : s.damage[i].ids) {
      if (id < 0) c->Fail(f + "ids", std::to_string(id) + " is not a marker id (>= 0)");
    }
  }
}

void CheckCamera(const Scene& s, const SceneLimits& l, Checker* c) {
  const Camera& cam = s.camera;
  if (cam.width < 1 || cam.width > l.max_image_side) {
    c->Fail("camera.width", std::to_string(cam.width) + " is outside [1, " +
                                std::to_string(l.max_image_side) + "] pixels");
  }
  if (cam.height < 1 || cam.height > l.max_image_side) {
    c->Fail("camera.height", std::to_string(cam.height) + " is outside [1, " +
                                 std::to_string(l.max_image_side) + "] pixels");
  }
  if (int64_t{cam.width} * cam.height > l.max_image_pixels) {
    c->Fail("camera", std::to_string(cam.width) + "x" + std::to_string(cam.height) +
                          " is more than " + std::to_string(l.max_image_pixels) + " pixels");
  }
  for (size_t i = 0; i < cam.params.size(); ++i) {
    c->Finite("camera.params[" + std::to_string(i) + "]", cam.params[i]);
  }
  if (cam.params.size() >= 2 && (!(cam.fx() > 0) || !(cam.fy() > 0))) {
    c->Fail("camera.fx", "focal lengths must be positive");
  }
}

void CheckTrajectory(const Scene& s, const SceneLimits& l, Checker* c) {
  const TrajectorySpec& t = s.trajectory;
  if (t.frames < 1 || t.frames > l.max_frames) {
    c->Fail("trajectory.frames",
            std::to_string(t.frames) + " is outside [1, " + std::to_string(l.max_frames) + "]");
  }
  c->Range("trajectory.fps", t.fps, 1e-3, l.max_fps, "frames/s");
  c->Range("trajectory.start_time", t.start_time, 0.0, 1e11, "Unix seconds");
  c->Range("trajectory.distance_min", t.distance_min, 0.0, l.max_distance, "m");
  c->Range("trajectory.distance_max", t.distance_max, 0.0, l.max_distance, "m");
  c->Range("trajectory.distance_start", t.distance_start, 0.0, l.max_distance, "m");
  c->Range("trajectory.distance_end", t.distance_end, 0.0, l.max_distance, "m");
  c->Range("trajectory.orbit_min_deg", t.orbit_min_deg, -360.0, 360.0, "degrees");
  c->Range("trajectory.orbit_max_deg", t.orbit_max_deg, -360.0, 360.0, "degrees");
  if (t.passes > l.max_passes) {
    c->Fail("trajectory.passes",
            std::to_string(t.passes) + " is more than " + std::to_string(l.max_passes));
  }
  c->Range("trajectory.shake", t.shake, 0.0, l.max_jitter_scale, "");
  c->Range("trajectory.x", t.x, -s.beam_size.x(), s.beam_size.x(), "m (beam frame)");
  c->Range("trajectory.tilt_deg", t.tilt_deg, -89.0, 89.0, "degrees");
  c->Range("trajectory.vibration_scale", t.vibration_scale, 0.0, l.max_jitter_scale, "");
}

void CheckEffects(const Scene& s, const SceneLimits& l, Checker* c) {
  const EffectsSpec& e = s.effects;
  if (e.chips > l.max_chips) {
    c->Fail("effects.chips", std::to_string(e.chips) + " is more than " +
                                 std::to_string(l.max_chips) + " per frame");
  }
  c->Range("effects.noise_sigma", e.noise_sigma, 0.0, l.max_noise_sigma, "grey levels");
  c->Range("effects.exposure_s", e.exposure_s, 0.0, l.max_exposure_s, "s");
  c->Range("effects.vignetting", e.vignetting, 0.0, 1.0, "");
  c->Range("effects.exposure_variation", e.exposure_variation, 0.0, 1.0, "");
  c->Range("effects.rolling_shutter_line_s", e.rolling_shutter_line_s, 0.0,
           l.max_frame_readout_s / std::max(1, s.camera.height), "s (a frame's readout <= 1 s)");
  for (size_t i = 0; i < e.beam_moves.size(); ++i) {
    const BeamMoveSpec& m = e.beam_moves[i];
    const std::string f = "effects.beam_moves[" + std::to_string(i) + "].";
    if (m.frame < 0) c->Fail(f + "frame", "must be >= 0");
    c->Finite(f + "translation", m.translation);
    c->AtMost(f + "translation", m.translation.norm(), l.max_move, "m");
    c->Finite(f + "rotation_deg", m.rotation_deg);
  }
}

}  // namespace

Status CheckScene(const Scene& scene, const std::string& where, const SceneLimits& limits) {
  Checker c(where);
  CheckBeam(scene, limits, &c);
  CheckTags(scene, limits, &c);
  CheckCamera(scene, limits, &c);
  CheckTrajectory(scene, limits, &c);
  CheckEffects(scene, limits, &c);
  return c.status();
}

}  // namespace kerf::synth
