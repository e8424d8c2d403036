#include "server/reconstruct/tag_segmentation.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>

namespace kerf {
namespace {

double DegToRad(double deg) { return deg * std::numbers::pi / 180.0; }

// Union-find over tag or segment indices.
class DisjointSets {
 public:
  explicit DisjointSets(int n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  int Find(int i) {
    while (parent_[i] != i) i = parent_[i] = parent_[parent_[i]];
    return i;
  }
  void Union(int a, int b) { parent_[Find(a)] = Find(b); }

 private:
  std::vector<int> parent_;
};

// RMS distance of the corners of `tags[indices]` to `plane`.
double RmsDistance(const std::vector<TagQuad>& tags, const std::vector<int>& indices,
                   const FacePlane& plane) {
  double sum = 0.0;
  int n = 0;
  for (int i : indices) {
    for (const auto& c : tags[i].corners) {
      sum += plane.SignedDistance(c) * plane.SignedDistance(c);
      ++n;
    }
  }
  return n ? std::sqrt(sum / n) : 0.0;
}

}  // namespace

Eigen::Vector3d TagQuad::Centre() const {
  return (corners[0] + corners[1] + corners[2] + corners[3]) / 4.0;
}

Eigen::Vector3d TagQuad::Normal() const {
  const Eigen::Vector3d n = (corners[2] - corners[0]).cross(corners[1] - corners[3]);
  const double len = n.norm();
  return len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::UnitZ();
}

std::string TagSegmentationOptions::Check() const {
  if (!(normal_angle_deg > 0 && normal_angle_deg < 90))
    return "normal_angle_deg must be in (0, 90)";
  if (!(neighbour_distance > 0)) return "neighbour_distance must be > 0 (metres)";
  if (!(plane_distance > 0)) return "plane_distance must be > 0 (metres)";
  if (!(merge_angle_deg >= 0 && merge_angle_deg < 90)) return "merge_angle_deg must be in [0, 90)";
  if (!(merge_distance >= 0)) return "merge_distance must be >= 0 (metres)";
  if (min_tags_per_face < 1) return "min_tags_per_face must be >= 1";
  return "";
}

FacePlane FitFacePlane(const std::vector<TagQuad>& tags, const std::vector<int>& indices) {
  FacePlane plane;
  plane.tags = indices;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Vector3d mean_normal = Eigen::Vector3d::Zero();
  int n = 0;
  for (int i : indices) {
    for (const auto& c : tags[i].corners) mean += c;
    n += 4;
    mean_normal += tags[i].Normal();
  }
  if (n == 0) return plane;
  mean /= n;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i : indices) {
    for (const auto& c : tags[i].corners) cov += (c - mean) * (c - mean).transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Vector3d normal = eig.eigenvectors().col(0);  // smallest eigenvalue
  // A single tag (or a thin stripe seen edge-on) can make the smallest
  // direction ill-defined; the tags' own normals then decide.
  if (normal.dot(mean_normal) < 0) normal = -normal;
  plane.normal = normal.normalized();
  plane.offset = plane.normal.dot(mean);
  plane.rms_distance = RmsDistance(tags, indices, plane);
  for (int i : indices) {
    const double c = std::clamp(tags[i].Normal().dot(plane.normal), -1.0, 1.0);
    plane.max_tag_angle_deg =
        std::max(plane.max_tag_angle_deg, std::acos(c) * 180.0 / std::numbers::pi);
  }
  return plane;
}

Status SegmentTags(const TagSegmentationOptions& options, const std::vector<TagQuad>& tags,
                   TagSegmentation* segmentation) {
  const std::string error = options.Check();
  if (!error.empty()) return Status::Error("tag segmentation options: " + error);
  const int n = static_cast<int>(tags.size());
  std::vector<Eigen::Vector3d> centres(n), normals(n);
  for (int i = 0; i < n; ++i) {
    if (!tags[i].corners[0].allFinite() || !tags[i].corners[1].allFinite() ||
        !tags[i].corners[2].allFinite() || !tags[i].corners[3].allFinite()) {
      return Status::Error("tag " + std::to_string(tags[i].id) + ": non-finite corner");
    }
    centres[i] = tags[i].Centre();
    normals[i] = tags[i].Normal();
  }
  const double cos_normal = std::cos(DegToRad(options.normal_angle_deg));
  DisjointSets sets(n);
  // O(n^2) is fine: a beam carries a few hundred tags at most (745 in the
  // largest TSLAM scan, ~0.3 M pair tests, about a millisecond).
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (normals[i].dot(normals[j]) < cos_normal) continue;
      const Eigen::Vector3d d = centres[j] - centres[i];
      if (d.squaredNorm() > options.neighbour_distance * options.neighbour_distance) continue;
      if (std::abs(normals[i].dot(d)) > options.plane_distance) continue;
      if (std::abs(normals[j].dot(d)) > options.plane_distance) continue;
      sets.Union(i, j);
    }
  }
  std::vector<std::vector<int>> groups;
  {
    std::vector<int> group_of_root(n, -1);
    for (int i = 0; i < n; ++i) {
      const int root = sets.Find(i);
      if (group_of_root[root] < 0) {
        group_of_root[root] = static_cast<int>(groups.size());
        groups.emplace_back();
      }
      groups[group_of_root[root]].push_back(i);
    }
  }
  std::vector<FacePlane> planes;
  for (const auto& g : groups) planes.push_back(FitFacePlane(tags, g));

  // Merge coplanar segments until nothing changes; biggest first so that the
  // well-determined planes absorb the small ones.
  const double cos_merge = std::cos(DegToRad(options.merge_angle_deg));
  bool merged = true;
  while (merged) {
    merged = false;
    std::sort(planes.begin(), planes.end(),
              [](const FacePlane& a, const FacePlane& b) { return a.tags.size() > b.tags.size(); });
    for (size_t a = 0; a < planes.size() && !merged; ++a) {
      for (size_t b = a + 1; b < planes.size() && !merged; ++b) {
        if (planes[a].normal.dot(planes[b].normal) < cos_merge) continue;
        // The smaller segment must lie on the bigger one's plane (its own
        // plane may be poorly determined: a ring of three tags across a face).
        if (RmsDistance(tags, planes[b].tags, planes[a]) > options.merge_distance) continue;
        std::vector<int> all = planes[a].tags;
        all.insert(all.end(), planes[b].tags.begin(), planes[b].tags.end());
        FacePlane joined = FitFacePlane(tags, all);
        planes[a] = joined;
        planes.erase(planes.begin() + static_cast<long>(b));
        merged = true;
      }
    }
  }

  TagSegmentation result;
  result.face_of_tag.assign(n, -1);
  for (FacePlane& p : planes) {
    if (static_cast<int>(p.tags.size()) < options.min_tags_per_face) continue;
    std::sort(p.tags.begin(), p.tags.end());
    for (int t : p.tags) result.face_of_tag[t] = static_cast<int>(result.faces.size());
    result.faces.push_back(std::move(p));
  }
  *segmentation = std::move(result);
  return Status::Ok();
}

}  // namespace kerf
