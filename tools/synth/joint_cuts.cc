#include "tools/synth/joint_cuts.h"

#include <cmath>
#include <numbers>

#include "tools/synth/tag_layout.h"

namespace kerf::synth {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
}  // namespace

Status JointToCut(const JointSpec& j, const Eigen::Vector3d& beam_size, CutBox* cut) {
  const Eigen::Vector3d half = beam_size / 2;
  const double margin = 0.01;  // cuts reach past the surfaces they open
  cut->from_frame = j.from_frame;
  if (j.type == "box") {
    cut->T_beam_box = Rigid3d::Identity();
    cut->T_beam_box.linear() = RotationFromAngleAxis(j.rotation_deg * kDeg);
    cut->T_beam_box.translation() = j.centre;
    cut->half_size = j.size / 2;
    return Status::Ok();
  }
  const int face = FaceCode(j.face);
  Eigen::Vector3d n, a, b;
  FaceAxes(face, &n, &a, &b);
  const double face_offset = half[face / 2];
  const double face_half = std::abs(b.dot(half));
  if (j.depth >= 2 * face_offset) {
    return Status::Error("joint " + j.type + ": depth " + std::to_string(j.depth) +
                         " m cuts through the beam");
  }
  const double sign = j.end == "+x" ? 1.0 : -1.0;
  if (j.type == "scarf") {
    // A splayed end: one sloping face from the face's surface `length` from
    // the end down to `depth` at the end (angle_deg, when set, gives the
    // slope instead). In face coordinates (a, b, n): d runs down the slope
    // towards the end, u is the sloping face's normal into the cut. The
    // box's inner side passes through the top edge of the slope and leans
    // over the cut, so it removes nothing else.
    const double theta =
        j.angle_deg != 0.0 ? std::abs(j.angle_deg) * kDeg : std::atan(j.depth / j.length);
    if (j.length * std::tan(theta) >= 2 * face_offset) {
      return Status::Error("joint scarf: the slope cuts through the beam");
    }
    const Eigen::Vector3d ex(std::cos(theta), 0, -sign * std::sin(theta));  // sign * d
    const Eigen::Vector3d u(sign * std::sin(theta), 0, std::cos(theta));
    Eigen::Matrix3d face_frame;
    face_frame << a, b, n;
    Eigen::Matrix3d box_in_face;
    box_in_face << ex, Eigen::Vector3d::UnitY(), u;
    const double slope_length = j.length / std::cos(theta) + margin;
    const double height = j.length * std::tan(theta) + margin;
    const Eigen::Vector3d inner(half.x() * sign - sign * j.length, 0, face_offset);
    const Eigen::Vector3d centre = inner + sign * ex * slope_length / 2 + u * height / 2;
    cut->T_beam_box = Rigid3d::Identity();
    cut->T_beam_box.linear() = face_frame * box_in_face;
    cut->T_beam_box.translation() = face_frame * centre;
    cut->half_size = Eigen::Vector3d(slope_length / 2, face_half + margin, height / 2);
    return Status::Ok();
  }
  double along_lo = j.x - j.length / 2, along_hi = j.x + j.length / 2;
  double across_lo = -face_half - margin, across_hi = face_half + margin;
  if (j.type == "half-lap") {
    along_lo = sign > 0 ? half.x() - j.length : -half.x() - margin;
    along_hi = sign > 0 ? half.x() + margin : -half.x() + j.length;
  }
  if (j.type == "notch") {
    across_lo = face_half - j.depth;
  }
  const double n_lo = face_offset - j.depth, n_hi = face_offset + margin;
  Eigen::Matrix3d R;
  R.col(0) = a;
  R.col(1) = b;
  R.col(2) = n;
  R = R * RotationFromAngleAxis(Eigen::Vector3d(0, j.angle_deg * kDeg, 0));
  cut->T_beam_box = Rigid3d::Identity();
  cut->T_beam_box.linear() = R;
  cut->T_beam_box.translation() =
      a * (along_lo + along_hi) / 2 + b * (across_lo + across_hi) / 2 + n * (n_lo + n_hi) / 2;
  cut->half_size =
      Eigen::Vector3d((along_hi - along_lo) / 2, (across_hi - across_lo) / 2, (n_hi - n_lo) / 2);
  return Status::Ok();
}

Status SceneSolid(const Scene& scene, BeamSolid* solid) {
  std::vector<CutBox> cuts;
  for (size_t i = 0; i < scene.joints.size(); ++i) {
    CutBox cut;
    KERF_RETURN_IF_ERROR(JointToCut(scene.joints[i], scene.beam_size, &cut)
                             .WithContext("beam.joints[" + std::to_string(i) + "]"));
    cuts.push_back(cut);
  }
  *solid = BeamSolid(scene.beam_size, cuts);
  return Status::Ok();
}

}  // namespace kerf::synth
