#include "server/slam/keypoint_map.h"

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

namespace kerf {
namespace {

int Hamming(const std::array<uint64_t, 4>& a, const std::array<uint64_t, 4>& b) {
  return __builtin_popcountll(a[0] ^ b[0]) + __builtin_popcountll(a[1] ^ b[1]) +
         __builtin_popcountll(a[2] ^ b[2]) + __builtin_popcountll(a[3] ^ b[3]);
}

double OctaveScale(int octave, double factor) { return std::pow(factor, octave); }

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Features bucketed into square cells for radius searches.
class FeatureGrid {
 public:
  FeatureGrid(const KeypointFeatures& f, int width, int height, double cell)
      : cell_(cell),
        nx_(std::max(1, int(std::ceil(width / cell)))),
        ny_(std::max(1, int(std::ceil(height / cell)))),
        cells_(size_t(nx_) * ny_) {
    for (size_t i = 0; i < f.size(); ++i) {
      const int cx = std::clamp(int(f.pixels[i].x() / cell_), 0, nx_ - 1);
      const int cy = std::clamp(int(f.pixels[i].y() / cell_), 0, ny_ - 1);
      cells_[size_t(cy) * nx_ + cx].push_back(int(i));
    }
  }
  template <typename F>
  void ForEachNear(const Eigen::Vector2d& p, double r, F&& f) const {
    const int x0 = std::max(0, int((p.x() - r) / cell_)),
              x1 = std::min(nx_ - 1, int((p.x() + r) / cell_));
    const int y0 = std::max(0, int((p.y() - r) / cell_)),
              y1 = std::min(ny_ - 1, int((p.y() + r) / cell_));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        for (int i : cells_[size_t(y) * nx_ + x]) f(i);
      }
    }
  }

 private:
  double cell_;
  int nx_, ny_;
  std::vector<std::vector<int>> cells_;
};

// Linear (DLT) triangulation from normalised coordinates and camera-from-beam poses.
bool TriangulateDlt(const std::vector<Rigid3d>& T_camera_beam,
                    const std::vector<Eigen::Vector2d>& normalized, Eigen::Vector3d* point) {
  Eigen::MatrixXd A(2 * T_camera_beam.size(), 4);
  for (size_t i = 0; i < T_camera_beam.size(); ++i) {
    const Eigen::Matrix<double, 3, 4> P = T_camera_beam[i].matrix().topRows<3>();
    A.row(2 * i) = normalized[i].x() * P.row(2) - P.row(0);
    A.row(2 * i + 1) = normalized[i].y() * P.row(2) - P.row(1);
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d X = svd.matrixV().col(3);
  if (std::abs(X(3)) < 1e-12) return false;
  *point = X.head<3>() / X(3);
  return point->allFinite();
}

}  // namespace

bool KeypointOptions::Check(std::string* error) const {
  auto fail = [&](const char* what) {
    if (error) *error = what;
    return false;
  };
  if (!(tau_m > 0)) return fail("keypoints.tau_m must be > 0");
  if (orb_features < 10) return fail("keypoints.orb_features must be >= 10");
  if (!(orb_scale_factor > 1.0f)) return fail("keypoints.orb_scale_factor must be > 1");
  if (orb_levels < 1) return fail("keypoints.orb_levels must be >= 1");
  if (!(ratio > 0 && ratio <= 1)) return fail("keypoints.ratio must be in (0, 1]");
  if (min_tracking_inliers < 6) return fail("keypoints.min_tracking_inliers must be >= 6");
  if (triangulation_neighbours < 1) return fail("keypoints.triangulation_neighbours must be >= 1");
  if (!(max_depth_factor > 1)) return fail("keypoints.max_depth_factor must be > 1");
  if (min_observations < 2) return fail("keypoints.min_observations must be >= 2");
  return true;
}

KeypointMap::KeypointMap(const Camera& camera, const KeypointOptions& options)
    : camera_(camera), options_(options) {}

KeypointMap::~KeypointMap() = default;

KeypointFeatures KeypointMap::Extract(const cv::Mat& image) const {
  KeypointFeatures out;
  if (image.empty()) return out;
  cv::Mat gray = image;
  if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  if (gray.depth() != CV_8U) gray.convertTo(gray, CV_8U);
  // One detector per thread: cv::ORB keeps scratch buffers.
  thread_local cv::Ptr<cv::ORB> orb;
  thread_local KeypointOptions made_for;
  if (!orb || made_for.orb_features != options_.orb_features ||
      made_for.orb_scale_factor != options_.orb_scale_factor ||
      made_for.orb_levels != options_.orb_levels ||
      made_for.orb_fast_threshold != options_.orb_fast_threshold) {
    orb = cv::ORB::create(options_.orb_features, options_.orb_scale_factor, options_.orb_levels, 31,
                          0, 2, cv::ORB::HARRIS_SCORE, 31, options_.orb_fast_threshold);
    made_for = options_;
  }
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  orb->detectAndCompute(gray, cv::noArray(), keypoints, descriptors);
  out.pixels.reserve(keypoints.size());
  for (size_t i = 0; i < keypoints.size(); ++i) {
    const Eigen::Vector2d px(keypoints[i].pt.x, keypoints[i].pt.y);
    Eigen::Vector2d n;
    if (!camera_.Undistort(px, &n)) continue;
    out.pixels.push_back(px);
    out.normalized.push_back(n);
    out.octaves.push_back(keypoints[i].octave);
    std::array<uint64_t, 4> d;
    std::memcpy(d.data(), descriptors.ptr<uint8_t>(int(i)), 32);
    out.descriptors.push_back(d);
  }
  return out;
}

std::vector<std::pair<int, int>> KeypointMap::MatchByProjection(
    const KeypointFeatures& features, const Rigid3d& T_beam_camera, double radius_px,
    const std::vector<int>* skip_features) const {
  std::vector<std::pair<int, int>> matches;
  if (features.size() == 0 || landmarks_.empty()) return matches;
  const FeatureGrid grid(features, camera_.width, camera_.height, 32.0);
  const Rigid3d T_camera_beam = T_beam_camera.inverse();
  // Best landmark per feature (a feature takes one landmark).
  std::vector<int> best_landmark(features.size(), -1), best_distance(features.size(), 1 << 20);
  for (size_t l = 0; l < landmarks_.size(); ++l) {
    const Landmark& lm = landmarks_[l];
    if (lm.bad) continue;
    const Eigen::Vector3d p = T_camera_beam * lm.position;
    if (p.z() < 0.02) continue;
    Eigen::Vector2d px;
    if (!camera_.Project(p, &px) || !camera_.InImage(px)) continue;
    int best = 1 << 20, second = 1 << 20, best_i = -1;
    grid.ForEachNear(px, radius_px, [&](int i) {
      if (skip_features && (*skip_features)[i] >= 0) return;
      if ((features.pixels[i] - px).squaredNorm() > radius_px * radius_px) return;
      const int d = Hamming(lm.descriptor, features.descriptors[i]);
      if (d < best) {
        second = best;
        best = d;
        best_i = i;
      } else if (d < second) {
        second = d;
      }
    });
    if (best_i < 0 || best > options_.max_hamming || best > options_.ratio * second) continue;
    if (best < best_distance[best_i]) {
      best_distance[best_i] = best;
      best_landmark[best_i] = int(l);
    }
  }
  for (size_t i = 0; i < features.size(); ++i) {
    if (best_landmark[i] >= 0) matches.emplace_back(best_landmark[i], int(i));
  }
  return matches;
}

bool KeypointMap::Track(const KeypointFeatures& features, const Rigid3d& prior,
                        const std::vector<PointMatch>& extra, KeypointTrackResult* result,
                        std::string* why) const {
  std::vector<std::pair<int, int>> matches =
      MatchByProjection(features, prior, options_.search_radius_px, nullptr);
  if (int(matches.size()) < 2 * options_.min_tracking_inliers) {
    matches = MatchByProjection(features, prior, options_.wide_search_radius_px, nullptr);
  }
  result->matches = int(matches.size());
  if (int(matches.size()) < options_.min_tracking_inliers) {
    if (why) *why = "keypoints: " + std::to_string(matches.size()) + " landmark matches";
    return false;
  }
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  std::vector<Eigen::Vector2d> pixels;
  for (const auto& [l, i] : matches) {
    const Eigen::Vector3d& p = landmarks_[l].position;
    object.emplace_back(p.x(), p.y(), p.z());
    image.emplace_back(features.normalized[i].x(), features.normalized[i].y());
    pixels.push_back(features.pixels[i]);
  }
  for (const PointMatch& m : extra) {
    Eigen::Vector2d n;
    if (!camera_.Undistort(m.pixel, &n)) continue;
    object.emplace_back(m.point_beam.x(), m.point_beam.y(), m.point_beam.z());
    image.emplace_back(n.x(), n.y());
    pixels.push_back(m.pixel);
  }
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  auto to_cv = [](const Rigid3d& T_cb, cv::Mat* rvec, cv::Mat* tvec) {
    cv::Mat R(3, 3, CV_64F);
    *tvec = cv::Mat(3, 1, CV_64F);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) R.at<double>(r, c) = T_cb.linear()(r, c);
      tvec->at<double>(r) = T_cb.translation()(r);
    }
    cv::Rodrigues(R, *rvec);
  };
  auto from_cv = [](const cv::Mat& rvec, const cv::Mat& tvec) {
    cv::Mat R;
    cv::Rodrigues(rvec, R);
    Rigid3d T = Rigid3d::Identity();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) T.linear()(r, c) = R.at<double>(r, c);
      T.translation()(r) = tvec.at<double>(r);
    }
    return T;
  };
  // Correspondences within `threshold_px` (scaled by the octave) at T_cb.
  const int n_landmark = int(matches.size());
  auto inliers_at = [&](const Rigid3d& T_cb, double threshold_px) {
    std::vector<int> in;
    for (size_t m = 0; m < object.size(); ++m) {
      Eigen::Vector2d px;
      if (!camera_.Project(T_cb * Eigen::Vector3d(object[m].x, object[m].y, object[m].z), &px))
        continue;
      const double scale = int(m) < n_landmark ? OctaveScale(features.octaves[matches[m].second],
                                                             options_.orb_scale_factor)
                                               : 1.0;
      if ((px - pixels[m]).norm() < threshold_px * scale) in.push_back(int(m));
    }
    return in;
  };
  // Weighted Gauss-Newton on the normalised reprojection errors: ORB
  // positions are good to ~1 px x 1.2^octave, marker corners to ~0.1-0.2 px,
  // so one marker's corners must count for more than a few dozen keypoints
  // (with equal weights the keypoints' noise moves a pose that two markers
  // fix well by millimetres along the weakly constrained direction).
  std::vector<double> weight(object.size());
  for (size_t m = 0; m < object.size(); ++m) {
    weight[m] = int(m) < n_landmark ? 1.0 / OctaveScale(features.octaves[matches[m].second],
                                                        options_.orb_scale_factor)
                                    : 1.0 / options_.marker_corner_sigma_px;
  }
  auto refine = [&](const Rigid3d& T_cb, const std::vector<int>& in) {
    Rigid3d T_cur = T_cb;
    const double huber = 2.0 / camera_.fx();
    for (int it = 0; it < 8; ++it) {
      Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
      for (int m : in) {
        const Eigen::Vector3d pc = T_cur * Eigen::Vector3d(object[m].x, object[m].y, object[m].z);
        if (pc.z() < 1e-3) continue;
        const Eigen::Vector2d r = pc.hnormalized() - Eigen::Vector2d(image[m].x, image[m].y);
        Eigen::Matrix<double, 2, 3> Jp;
        Jp << 1 / pc.z(), 0, -pc.x() / (pc.z() * pc.z()), 0, 1 / pc.z(),
            -pc.y() / (pc.z() * pc.z());
        Eigen::Matrix<double, 3, 6> Jx;  // d pc / d (v, w) for pc' = pc + v + w x pc
        Jx.leftCols<3>().setIdentity();
        Jx.rightCols<3>() << 0, pc.z(), -pc.y(), -pc.z(), 0, pc.x(), pc.y(), -pc.x(), 0;
        const Eigen::Matrix<double, 2, 6> J = Jp * Jx;
        const double e = r.norm() * weight[m];
        const double hw = e > huber ? huber / e : 1.0;  // Huber on the weighted error
        const double ww = weight[m] * weight[m] * hw;
        H += ww * J.transpose() * J;
        g += ww * J.transpose() * r;
      }
      const Eigen::Matrix<double, 6, 1> d = H.ldlt().solve(-g);
      if (!d.allFinite()) break;
      Rigid3d D = Rigid3d::Identity();
      D.linear() = RotationFromAngleAxis(d.tail<3>());
      D.translation() = d.head<3>();
      T_cur = D * T_cur;
      if (d.norm() < 1e-9) break;
    }
    return T_cur;
  };
  auto landmark_inliers = [&](const std::vector<int>& in) {
    return int(std::count_if(in.begin(), in.end(), [&](int m) { return m < n_landmark; }));
  };
  // From the prior: shrinking inlier gates and refinements (the prior is
  // good to a few pixels while tracking); RANSAC only if that fails.
  Rigid3d T = prior.inverse();
  std::vector<int> in;
  for (double gate : {options_.wide_search_radius_px / 2, 3 * options_.pnp_threshold_px,
                      options_.pnp_threshold_px}) {
    in = inliers_at(T, gate);
    if (landmark_inliers(in) < options_.min_tracking_inliers) break;
    T = refine(T, in);
  }
  in = inliers_at(T, options_.pnp_threshold_px);
  if (landmark_inliers(in) < std::max<double>(options_.min_tracking_inliers, 0.3 * n_landmark)) {
    cv::Mat rvec, tvec;
    to_cv(prior.inverse(), &rvec, &tvec);
    std::vector<int> ransac;
    if (cv::solvePnPRansac(object, image, K, cv::noArray(), rvec, tvec, true, 100,
                           options_.pnp_threshold_px / camera_.fx(), 0.99, ransac,
                           cv::SOLVEPNP_ITERATIVE) &&
        int(ransac.size()) >= options_.min_tracking_inliers) {
      Rigid3d T2 = refine(from_cv(rvec, tvec), ransac);
      std::vector<int> in2 = inliers_at(T2, options_.pnp_threshold_px);
      if (landmark_inliers(in2) > landmark_inliers(in)) {
        T = T2;
        in = std::move(in2);
      }
    }
  }
  result->landmark_of_feature.assign(features.size(), -1);
  result->inliers = 0;
  for (int m : in) {
    if (m >= n_landmark) continue;
    result->landmark_of_feature[matches[m].second] = matches[m].first;
    ++result->inliers;
  }
  // A pose that explains few of its matches is a wrong basin, not a pose.
  if (result->inliers < std::max<double>(options_.min_tracking_inliers, 0.3 * n_landmark)) {
    if (why) {
      *why = "keypoints: " + std::to_string(result->inliers) + " of " + std::to_string(n_landmark) +
             " landmark matches are inliers";
    }
    return false;
  }
  result->T_beam_camera = T.inverse();
  return true;
}

void KeypointMap::AddKeyframe(int keyframe, const Rigid3d& T_beam_camera, KeypointFeatures features,
                              const std::vector<int>& tracked,
                              const std::vector<double>& marker_depths) {
  const int slot = int(keyframes_.size());
  if (keyframe >= int(slot_of_keyframe_.size())) slot_of_keyframe_.resize(keyframe + 1, -1);
  slot_of_keyframe_[keyframe] = slot;
  KeyframeSlot s;
  s.keyframe = keyframe;
  s.T_beam_camera = T_beam_camera;
  s.landmark.assign(features.size(), -1);
  s.features = std::move(features);
  keyframes_.push_back(std::move(s));
  KeyframeSlot& kf = keyframes_.back();

  // Re-observed landmarks.
  // The tracking inliers, then every other landmark by projection at the
  // refined pose (more observations per landmark: its position improves with
  // each, and the keyframe chain is held together by more of them).
  std::vector<std::pair<int, int>> seen;
  std::vector<int> taken(kf.features.size(), -1);
  if (!tracked.empty() && tracked.size() == kf.features.size()) {
    std::vector<char> landmark_taken(landmarks_.size(), 0);
    for (size_t i = 0; i < tracked.size(); ++i) {
      if (tracked[i] < 0) continue;
      seen.emplace_back(tracked[i], int(i));
      taken[i] = tracked[i];
      landmark_taken[tracked[i]] = 1;
    }
    for (const auto& m :
         MatchByProjection(kf.features, T_beam_camera, options_.search_radius_px, &taken)) {
      if (!landmark_taken[m.first]) seen.push_back(m);
    }
  } else {
    seen = MatchByProjection(kf.features, T_beam_camera, options_.search_radius_px, nullptr);
  }
  const Rigid3d T_camera_beam = T_beam_camera.inverse();
  std::vector<double> depths;
  for (const auto& [l, i] : seen) {
    Landmark& lm = landmarks_[l];
    bool already = false;
    for (const auto& o : lm.observations) already |= o.first == slot;
    if (already) continue;
    // Guided matches are checked against the pose before being kept: near
    // the projection (a landmark from two close views may be off by a few
    // pixels), then re-triangulated from all its views, which must agree.
    Eigen::Vector2d px;
    const Eigen::Vector3d p = T_camera_beam * lm.position;
    if (!camera_.Project(p, &px) ||
        (px - kf.features.pixels[i]).norm() >
            2 * options_.pnp_threshold_px *
                OctaveScale(kf.features.octaves[i], options_.orb_scale_factor)) {
      continue;
    }
    lm.observations.emplace_back(slot, i);
    if (!RefineLandmark(l)) {
      lm.observations.pop_back();
      continue;
    }
    kf.landmark[i] = l;
    depths.push_back((T_camera_beam * lm.position).z());
  }
  // Background test reference: the markers, else the landmarks it re-found.
  double reference = Median(marker_depths);
  if (!std::isfinite(reference) && depths.size() >= 10) reference = Median(depths);
  if (!std::isfinite(reference)) return;
  const double max_depth = options_.max_depth_factor * reference;
  const double min_depth = std::max(0.02, reference / (2 * options_.max_depth_factor));
  for (int back = 1; back <= options_.triangulation_neighbours && slot - back >= 0; ++back) {
    Triangulate(slot, slot - back, min_depth, max_depth);
  }
}

void KeypointMap::Triangulate(int slot_new, int slot_old, double min_depth, double max_depth) {
  KeyframeSlot& a = keyframes_[slot_new];
  KeyframeSlot& b = keyframes_[slot_old];
  const Rigid3d T_a = a.T_beam_camera.inverse(), T_b = b.T_beam_camera.inverse();
  // X_a = R X_b + t; epipolar line of x_b in a: E x_b, E = [t]x R.
  const Rigid3d T_ab = T_a * b.T_beam_camera;
  const Eigen::Vector3d t = T_ab.translation();
  if (t.norm() < 1e-4) return;  // no baseline
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  const Eigen::Matrix3d E = tx * T_ab.linear();
  const double epipolar = options_.epipolar_px / camera_.fx();
  const Eigen::Vector3d centre_a = a.T_beam_camera.translation();
  const Eigen::Vector3d centre_b = b.T_beam_camera.translation();
  const double min_cos = std::cos(options_.min_parallax_deg * kDegToRad);

  std::vector<int> free_b;
  std::vector<Eigen::Vector3d> lines;  // epipolar line in a of each free feature of b
  for (size_t j = 0; j < b.features.size(); ++j) {
    if (b.landmark[j] >= 0) continue;
    const Eigen::Vector3d l = E * b.features.normalized[j].homogeneous();
    const double n = l.head<2>().norm();
    if (n < 1e-12) continue;
    free_b.push_back(int(j));
    lines.push_back(l / n);
  }
  // The beam lies within [min_depth, max_depth] of a: only the part of the
  // epipolar line between those depths is searched. Along the grain the
  // whole line crosses many look-alike features (the epipolar line of a
  // sideways sweep runs along the growth rings) and the ratio test would
  // refuse most true matches.
  const Rigid3d T_ba = T_b * a.T_beam_camera;
  // For each free feature of a: best and second best among the compatible
  // free features of b; then each b feature keeps its best a.
  std::vector<int> match_of_b(b.features.size(), -1), dist_of_b(b.features.size(), 1 << 20);
  for (size_t i = 0; i < a.features.size(); ++i) {
    if (a.landmark[i] >= 0) continue;
    const Eigen::Vector3d x = a.features.normalized[i].homogeneous();
    const double scale = OctaveScale(a.features.octaves[i], options_.orb_scale_factor);
    // The ray's segment in b (normalised coordinates).
    const Eigen::Vector3d near_b = T_ba * (x * min_depth), far_b = T_ba * (x * max_depth);
    if (far_b.z() <= 0.01) continue;
    const Eigen::Vector3d near_clipped =
        near_b.z() > 0.01
            ? near_b
            : far_b + (near_b - far_b) * ((far_b.z() - 0.01) / (far_b.z() - near_b.z()));
    const Eigen::Vector2d s0 = near_clipped.hnormalized(), s1 = far_b.hnormalized();
    const Eigen::Vector2d seg = s1 - s0;
    const double seg2 = std::max(seg.squaredNorm(), 1e-18);
    const double gate_b = 2 * epipolar * scale;
    int best = 1 << 20, second = 1 << 20, best_j = -1;
    for (size_t k = 0; k < free_b.size(); ++k) {
      if (std::abs(lines[k].dot(x)) > epipolar * scale) continue;
      const int j = free_b[k];
      const Eigen::Vector2d& xb = b.features.normalized[j];
      const double t = std::clamp((xb - s0).dot(seg) / seg2, 0.0, 1.0);
      if ((xb - s0 - t * seg).squaredNorm() > gate_b * gate_b) continue;
      if (std::abs(b.features.octaves[j] - a.features.octaves[i]) > 1) continue;
      const int d = Hamming(a.features.descriptors[i], b.features.descriptors[j]);
      if (d < best) {
        second = best;
        best = d;
        best_j = j;
      } else if (d < second) {
        second = d;
      }
    }
    if (best_j < 0 || best > options_.max_hamming || best > options_.ratio * second) continue;
    if (best < dist_of_b[best_j]) {
      dist_of_b[best_j] = best;
      match_of_b[best_j] = int(i);
    }
  }
  for (size_t j = 0; j < b.features.size(); ++j) {
    const int i = match_of_b[j];
    if (i < 0 || a.landmark[i] >= 0) continue;
    Eigen::Vector3d X;
    if (!TriangulateDlt({T_a, T_b}, {a.features.normalized[i], b.features.normalized[j]}, &X)) {
      continue;
    }
    const Eigen::Vector3d pa = T_a * X, pb = T_b * X;
    if (pa.z() < 0.02 || pb.z() < 0.02 || pa.z() > max_depth) continue;
    const double cos_parallax = (X - centre_a).normalized().dot((X - centre_b).normalized());
    if (cos_parallax > min_cos) continue;
    Eigen::Vector2d qa, qb;
    if (!camera_.Project(pa, &qa) || !camera_.Project(pb, &qb)) continue;
    const double sa = OctaveScale(a.features.octaves[i], options_.orb_scale_factor);
    const double sb = OctaveScale(b.features.octaves[int(j)], options_.orb_scale_factor);
    if ((qa - a.features.pixels[i]).norm() > options_.max_reprojection_px * sa ||
        (qb - b.features.pixels[j]).norm() > options_.max_reprojection_px * sb) {
      continue;
    }
    Landmark lm;
    lm.position = X;
    lm.descriptor = a.features.descriptors[i];
    lm.observations = {{slot_old, int(j)}, {slot_new, i}};
    a.landmark[i] = int(landmarks_.size());
    b.landmark[j] = int(landmarks_.size());
    landmarks_.push_back(lm);
  }
}

bool KeypointMap::RefineLandmark(int l) {
  Landmark& lm = landmarks_[l];
  const size_t n = lm.observations.size();
  if (n < 3) return n == 2 || n == 1;
  std::vector<Rigid3d> T(n);
  std::vector<Eigen::Vector2d> x(n);
  std::vector<double> w(n);
  for (size_t k = 0; k < n; ++k) {
    const KeyframeSlot& kf = keyframes_[lm.observations[k].first];
    const int i = lm.observations[k].second;
    T[k] = kf.T_beam_camera.inverse();
    x[k] = kf.features.normalized[i];
    w[k] = 1.0 / OctaveScale(kf.features.octaves[i], options_.orb_scale_factor);
  }
  Eigen::Vector3d X;
  if (!TriangulateDlt(T, x, &X)) return false;
  // Gauss-Newton on the normalised reprojection errors (the DLT minimises
  // an algebraic error).
  for (int it = 0; it < 4; ++it) {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (size_t k = 0; k < n; ++k) {
      const Eigen::Vector3d pc = T[k] * X;
      if (pc.z() < 0.02) return false;
      const Eigen::Vector2d r = pc.hnormalized() - x[k];
      Eigen::Matrix<double, 2, 3> J;
      J << 1 / pc.z(), 0, -pc.x() / (pc.z() * pc.z()), 0, 1 / pc.z(), -pc.y() / (pc.z() * pc.z());
      const Eigen::Matrix<double, 2, 3> JR = J * T[k].linear();
      H += w[k] * w[k] * JR.transpose() * JR;
      g += w[k] * w[k] * JR.transpose() * r;
    }
    const Eigen::Vector3d dx = H.ldlt().solve(-g);
    if (!dx.allFinite()) return false;
    X += dx;
    if (dx.norm() < 1e-7) break;
  }
  const double gate = options_.max_reprojection_px / camera_.fx();
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d pc = T[k] * X;
    if (pc.z() < 0.02 || (pc.hnormalized() - x[k]).norm() * w[k] > gate) return false;
  }
  lm.position = X;
  return true;
}

void KeypointMap::UpdateKeyframePose(int keyframe, const Rigid3d& T_beam_camera) {
  if (keyframe < 0 || keyframe >= int(slot_of_keyframe_.size())) return;
  const int slot = slot_of_keyframe_[keyframe];
  if (slot >= 0) keyframes_[slot].T_beam_camera = T_beam_camera;
}

KeypointBundle KeypointMap::MakeBundle(const std::vector<int>& markers_in_keyframe,
                                       const std::vector<int>& keyframes) const {
  KeypointBundle bundle;
  bundle.huber_px = options_.huber_px;
  bundle.outlier_threshold_px = options_.outlier_threshold_px;
  bundle.min_observations = options_.min_observations;
  bundle.keypoint_weight.resize(markers_in_keyframe.size());
  for (size_t k = 0; k < markers_in_keyframe.size(); ++k) {
    bundle.keypoint_weight[k] = 1.0 - MarkerWeight(markers_in_keyframe[k], options_.tau_m);
  }
  std::vector<bool> wanted(slot_of_keyframe_.size(), keyframes.empty());
  for (int k : keyframes) {
    if (k >= 0 && k < int(wanted.size())) wanted[k] = true;
  }
  for (size_t l = 0; l < landmarks_.size(); ++l) {
    const Landmark& lm = landmarks_[l];
    if (lm.bad || int(lm.observations.size()) < options_.min_observations) continue;
    bool any = false;
    for (const auto& o : lm.observations) any |= wanted[keyframes_[o.first].keyframe];
    if (!any) continue;
    const int point = int(bundle.points.size());
    bundle.points.push_back(lm.position);
    bundle.point_ids.push_back(int(l));
    for (const auto& [slot, i] : lm.observations) {
      const KeyframeSlot& kf = keyframes_[slot];
      KeypointBundle::Observation o;
      o.keyframe = kf.keyframe;
      o.point = point;
      o.pixel = kf.features.pixels[i];
      o.sigma_px = OctaveScale(kf.features.octaves[i], options_.orb_scale_factor);
      bundle.observations.push_back(o);
    }
  }
  return bundle;
}

void KeypointMap::ApplyBundle(const KeypointBundle& bundle) {
  for (size_t p = 0; p < bundle.points.size(); ++p) {
    landmarks_[bundle.point_ids[p]].position = bundle.points[p];
  }
  for (const KeypointBundle::Observation& o : bundle.observations) {
    if (!o.outlier) continue;
    Landmark& lm = landmarks_[bundle.point_ids[o.point]];
    const int slot = slot_of_keyframe_[o.keyframe];
    for (size_t k = 0; k < lm.observations.size(); ++k) {
      if (lm.observations[k].first != slot) continue;
      keyframes_[slot].landmark[lm.observations[k].second] = -1;
      lm.observations.erase(lm.observations.begin() + long(k));
      break;
    }
  }
  for (size_t l = 0; l < landmarks_.size(); ++l) {
    Landmark& lm = landmarks_[l];
    if (lm.bad || lm.observations.size() >= 2) continue;
    for (const auto& [slot, i] : lm.observations) keyframes_[slot].landmark[i] = -1;
    lm.observations.clear();
    lm.bad = true;
  }
}

void KeypointMap::ExportTo(BeamMap* map) const {
  map->keypoints.clear();
  for (Keyframe& kf : map->keyframes) kf.keypoint_observations.clear();
  for (const Landmark& lm : landmarks_) {
    if (lm.bad || int(lm.observations.size()) < options_.min_observations) continue;
    const int index = int(map->keypoints.size());
    Keypoint k;
    k.position_beam = lm.position;
    k.descriptor.resize(32);
    std::memcpy(k.descriptor.data(), lm.descriptor.data(), 32);
    map->keypoints.push_back(std::move(k));
    for (const auto& [slot, feature] : lm.observations) {
      const KeyframeSlot& s = keyframes_[slot];
      if (s.keyframe < 0 || size_t(s.keyframe) >= map->keyframes.size()) continue;
      KeypointObservation o;
      o.keypoint = index;
      o.pixel = s.features.pixels[feature];
      o.octave = s.features.octaves[feature];
      map->keyframes[s.keyframe].keypoint_observations.push_back(o);
    }
  }
}

std::vector<int> KeypointMap::CovisibleKeyframes(int keyframe) const {
  std::vector<int> out;
  if (keyframe < 0 || keyframe >= int(slot_of_keyframe_.size())) return out;
  const int slot = slot_of_keyframe_[keyframe];
  if (slot < 0) return out;
  std::vector<char> seen(keyframes_.size(), 0);
  seen[slot] = 1;
  for (int l : keyframes_[slot].landmark) {
    if (l < 0) continue;
    for (const auto& o : landmarks_[l].observations) {
      if (!seen[o.first]) {
        seen[o.first] = 1;
        out.push_back(keyframes_[o.first].keyframe);
      }
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

int KeypointMap::last_keyframe_observed() const {
  if (keyframes_.empty()) return 0;
  int n = 0;
  for (int l : keyframes_.back().landmark) n += l >= 0;
  return n;
}

bool KeypointMap::last_keyframe_pose(Rigid3d* T_beam_camera) const {
  if (keyframes_.empty()) return false;
  *T_beam_camera = keyframes_.back().T_beam_camera;
  return true;
}

}  // namespace kerf
