#include "tools/synth/tag_layout.h"

#include <cmath>
#include <map>
#include <numbers>

#include "server/markers/marker_texture.h"
#include "tools/synth/beam_solid.h"
#include "tools/synth/joint_cuts.h"

namespace kerf::synth {

int FaceCode(const std::string& face) {
  if (face == "+y") return 2;
  if (face == "-y") return 3;
  if (face == "top") return 4;
  if (face == "bottom") return 5;
  return -1;
}

void FaceAxes(int face, Eigen::Vector3d* n, Eigen::Vector3d* a, Eigen::Vector3d* b) {
  *n = Eigen::Vector3d::Zero();
  (*n)[face / 2] = (face % 2 == 0) ? 1.0 : -1.0;
  *a = Eigen::Vector3d::UnitX();
  *b = n->cross(*a);
}

std::array<Eigen::Vector3d, 4> TagCorners(const PlacedTag& tag) {
  const double h = tag.size / 2;
  return {tag.T_beam_marker * Eigen::Vector3d(-h, h, 0),
          tag.T_beam_marker * Eigen::Vector3d(h, h, 0),
          tag.T_beam_marker * Eigen::Vector3d(h, -h, 0),
          tag.T_beam_marker * Eigen::Vector3d(-h, -h, 0)};
}

namespace {

// Marker pose on a face: centre (along a, across b), marker x axis at
// `angle` from a (counter-clockwise about the normal).
Rigid3d PoseOnFace(const Eigen::Vector3d& beam_half, int face, double along, double across,
                   double angle) {
  Eigen::Vector3d n, a, b;
  FaceAxes(face, &n, &a, &b);
  const double offset = beam_half[face / 2];
  Rigid3d T = Rigid3d::Identity();
  const Eigen::Vector3d x = std::cos(angle) * a + std::sin(angle) * b;
  const Eigen::Vector3d y = n.cross(x);
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = n;
  T.translation() = n * offset + a * along + b * across;
  return T;
}

// Half the width of a face across the beam (along b).
double FaceHalfWidth(const Eigen::Vector3d& beam_half, int face) {
  Eigen::Vector3d n, a, b;
  FaceAxes(face, &n, &a, &b);
  return std::abs(b.dot(beam_half));
}

// Joint-face tags keep this far from the edges of their face (metres).
constexpr double kJointFaceMargin = 0.003;

// True when p lies on the surface of the solid at frame 0 with outward
// normal n (solid just behind it, air just in front).
bool OnSurface(const BeamSolid& solid, const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
  constexpr double kEps = 1e-5;
  return solid.Contains(p - kEps * n, 0) && !solid.Contains(p + kEps * n, 0);
}

// True when the rectangle of half sides (hx, hy) in the marker plane of T
// lies on the surface (5 x 5 samples, edges included: faces are convex
// polygons, so a sampled rectangle is a safe test up to the sample step).
bool RectangleOnSurface(const BeamSolid& solid, const Rigid3d& T, double hx, double hy) {
  const Eigen::Vector3d n = T.rotation().col(2);
  for (int i = 0; i <= 4; ++i) {
    for (int j = 0; j <= 4; ++j) {
      const Eigen::Vector3d p = T * Eigen::Vector3d((i / 2.0 - 1) * hx, (j / 2.0 - 1) * hy, 0);
      if (!OnSurface(solid, p, n)) return false;
    }
  }
  return true;
}

// Marker poses on the planar faces of the cuts existing at frame 0: a grid
// of touching tiles (pitch) centred on each exposed face, every tile with a
// margin to the face's edges. Marker x runs along the beam where the face
// allows (floors, notch walls, scarf faces), else across it (walls).
struct FaceTagPose {
  int face = -1;  // kNumBoxFaces + 6 * cut + the cut box's face code
  Rigid3d T_beam_marker;
};
std::vector<FaceTagPose> JointFaceTagPoses(const BeamSolid& solid, double pitch) {
  std::vector<FaceTagPose> poses;
  const double step = 0.001;  // metres, sampling of the exposed face extent
  for (size_t k = 0; k < solid.cuts().size(); ++k) {
    const CutBox& cut = solid.cuts()[k];
    if (cut.from_frame > 0) continue;  // cut during fabrication: no tags on it
    const Eigen::Matrix3d R = cut.T_beam_box.rotation();
    for (int code = 0; code < 6; ++code) {
      const int axis = code / 2;
      const double sign = code % 2 == 0 ? 1.0 : -1.0;
      const Eigen::Vector3d centre =
          cut.T_beam_box * (sign * cut.half_size[axis] * Eigen::Vector3d::Unit(axis));
      const Eigen::Vector3d n = -(R.col(axis) * sign);  // the solid's outward normal
      auto in_plane = [&](const Eigen::Vector3d& v) { return v - v.dot(n) * n; };
      Eigen::Vector3d ex = in_plane(Eigen::Vector3d::UnitX());
      if (ex.norm() < 0.3) ex = in_plane(Eigen::Vector3d::UnitY());
      ex.normalize();
      const Eigen::Vector3d ey = n.cross(ex);
      // Extent of the exposed part of this face in (ex, ey).
      const double reach = cut.half_size.norm();
      double a0 = 1e9, a1 = -1e9, b0 = 1e9, b1 = -1e9;
      for (double a = -reach; a <= reach; a += step) {
        for (double b = -reach; b <= reach; b += step) {
          const Eigen::Vector3d p = centre + a * ex + b * ey;
          const Eigen::Vector3d q = R.transpose() * (p - cut.T_beam_box.translation());
          bool in_face = true;
          for (int i = 0; i < 3; ++i) {
            if (i != axis) in_face = in_face && std::abs(q[i]) <= cut.half_size[i];
          }
          if (!in_face || !OnSurface(solid, p, n)) continue;
          a0 = std::min(a0, a);
          a1 = std::max(a1, a);
          b0 = std::min(b0, b);
          b1 = std::max(b1, b);
        }
      }
      if (a0 > a1) continue;  // the face is not part of the surface
      const int na = static_cast<int>(std::floor((a1 - a0 - 2 * kJointFaceMargin) / pitch + 1e-9));
      const int nb = static_cast<int>(std::floor((b1 - b0 - 2 * kJointFaceMargin) / pitch + 1e-9));
      for (int ib = 0; ib < nb; ++ib) {
        for (int ia = 0; ia < na; ++ia) {
          const double a = (a0 + a1) / 2 + (ia - (na - 1) / 2.0) * pitch;
          const double b = (b0 + b1) / 2 + (ib - (nb - 1) / 2.0) * pitch;
          FaceTagPose pose;
          pose.face = kNumBoxFaces + 6 * static_cast<int>(k) + code;
          pose.T_beam_marker = Rigid3d::Identity();
          pose.T_beam_marker.linear().col(0) = ex;
          pose.T_beam_marker.linear().col(1) = ey;
          pose.T_beam_marker.linear().col(2) = n;
          pose.T_beam_marker.translation() = centre + a * ex + b * ey;
          const double h = pitch / 2 + kJointFaceMargin;
          if (RectangleOnSurface(solid, pose.T_beam_marker, h, h)) poses.push_back(pose);
        }
      }
    }
  }
  return poses;
}

}  // namespace

Status LayoutTags(const Scene& scene, std::vector<PlacedTag>* tags) {
  const TagSpec& spec = scene.tags;
  double ratio = 1.25;
  KERF_RETURN_IF_ERROR(MarkerFamilyTileRatio(spec.family, &ratio).WithContext("tags.family"));
  int id_count = 0;
  KERF_RETURN_IF_ERROR(MarkerFamilyIdCount(spec.family, &id_count).WithContext("tags.family"));
  const double tile = spec.size * ratio;
  const double pitch = spec.pitch > 0 ? spec.pitch : tile;
  if (pitch < tile - 1e-12) {
    return Status::Error("tags.pitch " + std::to_string(pitch) + " m is smaller than the tile (" +
                         std::to_string(tile) + " m for " + spec.family + ")");
  }
  const Eigen::Vector3d half = scene.beam_size / 2;
  const double L = scene.beam_size.x();
  BeamSolid solid;
  if (spec.joint_faces) KERF_RETURN_IF_ERROR(SceneSolid(scene, &solid));
  std::vector<PlacedTag> result;
  int next_id = spec.first_id;
  auto add_pose = [&](int face, const Rigid3d& T, double paper_along, double paper_across) {
    if (!spec.x_ranges.empty()) {
      bool inside = false;
      const double x = T.translation().x();
      for (const auto& range : spec.x_ranges) inside = inside || (x >= range[0] && x <= range[1]);
      if (!inside) return;
    }
    // With joint faces tagged, the box faces keep only the stickers that
    // lie wholly on the surface the joints leave.
    if (spec.joint_faces && face < kNumBoxFaces &&
        !RectangleOnSurface(solid, T, paper_along / 2, paper_across / 2))
      return;
    PlacedTag t;
    t.id = next_id++;
    t.face = face;
    t.size = spec.size;
    t.T_beam_marker = T;
    t.paper_along = paper_along;
    t.paper_across = paper_across;
    result.push_back(t);
  };
  auto add = [&](int face, double along, double across, double angle, double paper_along,
                 double paper_across) {
    add_pose(face, PoseOnFace(half, face, along, across, angle), paper_along, paper_across);
  };
  for (const std::string& face_name : spec.faces) {
    const int face = FaceCode(face_name);
    const double face_half = FaceHalfWidth(half, face);
    if (spec.layout == "stripe") {
      std::vector<double> offsets = {0.0};
      if (spec.density == "high") offsets = {-face_half / 2, face_half / 2};
      for (double across0 : offsets) {
        if (std::abs(across0) + tile / 2 > face_half + 1e-9) {
          return Status::Error("tags: a " + std::to_string(tile) +
                               " m stripe does not fit on face " + face_name);
        }
        const double usable = L - 2 * spec.end_margin;
        const int count = static_cast<int>(std::floor(usable / pitch + 1e-9));
        const double first = -(count - 1) * pitch / 2;
        for (int k = 0; k < count; ++k) {
          const double along = first + k * pitch;
          // A sticker laid slightly crooked: a parabola through the ends.
          const double u = 2 * along / L;
          const double across = across0 + spec.curvature * (1 - u * u);
          const double angle = std::atan(-4 * spec.curvature * u / L);
          add(face, along, across, angle, pitch, tile);
        }
      }
    } else {  // ring
      const double spacing = spec.density == "high" ? 0.125 : 0.25;
      const int rings =
          static_cast<int>(std::floor((L - 2 * spec.end_margin - tile) / spacing + 1e-9)) + 1;
      const int across_count = static_cast<int>(std::floor(2 * face_half / pitch + 1e-9));
      for (int k = 0; k < rings; ++k) {
        const double along = (k - (rings - 1) / 2.0) * spacing;
        for (int j = 0; j < across_count; ++j) {
          const double across = (j - (across_count - 1) / 2.0) * pitch;
          // The ring's sticker runs across the face: marker x along b.
          add(face, along, across, std::numbers::pi / 2, pitch, tile);
        }
      }
    }
  }
  if (spec.joint_faces) {
    for (const FaceTagPose& pose : JointFaceTagPoses(solid, pitch))
      add_pose(pose.face, pose.T_beam_marker, pitch, pitch);
  }
  if (!result.empty() && (spec.first_id < 0 || result.back().id >= id_count)) {
    return Status::Error("tags: ids " + std::to_string(spec.first_id) + ".." +
                         std::to_string(result.back().id) + " do not fit family " + spec.family +
                         " (" + std::to_string(id_count) + " ids)");
  }
  std::map<int, PlacedTag*> by_id;
  for (PlacedTag& t : result) by_id[t.id] = &t;
  for (size_t i = 0; i < scene.damage.size(); ++i) {
    for (int id : scene.damage[i].ids) {
      auto it = by_id.find(id);
      if (it == by_id.end()) {
        return Status::Error("damage[" + std::to_string(i) + "]: id " + std::to_string(id) +
                             " is not on the beam");
      }
      if (scene.damage[i].kind == "removed") {
        it->second->removed_from_frame = scene.damage[i].from_frame;
      } else {
        it->second->scratched_from_frame = scene.damage[i].from_frame;
      }
    }
  }
  *tags = std::move(result);
  return Status::Ok();
}

}  // namespace kerf::synth
