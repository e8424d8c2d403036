#include "server/markers/quad_refine.h"

#include "server/markers/line_fit_frame.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace kerf {

bool LocateStepEdge(const cv::Mat& gray, const Eigen::Vector2d& origin,
                    const Eigen::Vector2d& normal, double inner, double outer, double step,
                    double min_gradient, Eigen::Vector2d* edge, double* weight, double* spread) {
  constexpr int kMaxSamples = 128;
  double f[kMaxSamples];
  const int n = std::min(kMaxSamples, static_cast<int>(std::ceil((inner + outer) / step)) + 1);
  if (n < 5) return false;
  const double s0 = -inner;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector2d p = origin + (s0 + k * step) * normal;
    if (!SampleBilinear(gray, p.x(), p.y(), &f[k])) return false;
  }
  double g[kMaxSamples];
  int best = -1;
  double best_g = 0.0;
  for (int k = 1; k + 1 < n; ++k) {
    g[k] = (f[k + 1] - f[k - 1]) / (2.0 * step);
    if (g[k] > best_g) {
      best_g = g[k];
      best = k;
    }
  }
  if (best < 0 || best_g < min_gradient) return false;
  // Centroid of the gradient over the contiguous peak (above 25 % of it).
  const double floor_g = 0.25 * best_g;
  int lo = best;
  int hi = best;
  while (lo - 1 >= 1 && g[lo - 1] > floor_g) --lo;
  while (hi + 1 <= n - 2 && g[hi + 1] > floor_g) ++hi;
  double sum_w = 0.0;
  double sum_ws = 0.0;
  for (int k = lo; k <= hi; ++k) {
    const double w = g[k] - floor_g;
    sum_w += w;
    sum_ws += w * (s0 + k * step);
  }
  if (sum_w <= 0.0) return false;
  const double centre = sum_ws / sum_w;
  *edge = origin + centre * normal;
  *weight = best_g;
  if (spread) {
    double sum_wss = 0.0;
    for (int k = lo; k <= hi; ++k) {
      const double d = s0 + k * step - centre;
      sum_wss += (g[k] - floor_g) * d * d;
    }
    *spread = std::sqrt(sum_wss / sum_w);
  }
  return true;
}

namespace {

// Weighted total-least-squares line through points; returns (a, b, c) with
// (a, b) unit and oriented along `outward`.
Eigen::Vector3d FitLine(const std::vector<Eigen::Vector2d>& pts, const std::vector<double>& w,
                        const Eigen::Vector2d& outward) {
  double sw = 0.0;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < pts.size(); ++i) {
    sw += w[i];
    mean += w[i] * pts[i];
  }
  mean /= sw;
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector2d d = pts[i] - mean;
    cov += w[i] * d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  Eigen::Vector2d normal = eig.eigenvectors().col(0);  // smallest eigenvalue
  if (normal.dot(outward) < 0) normal = -normal;
  return Eigen::Vector3d(normal.x(), normal.y(), -normal.dot(mean));
}

// The line with unit normal `normal` through the weighted mean of the points.
Eigen::Vector3d FitLineWithNormal(const std::vector<Eigen::Vector2d>& pts,
                                  const std::vector<double>& w, const Eigen::Vector2d& normal) {
  double sw = 0.0, sd = 0.0;
  for (size_t i = 0; i < pts.size(); ++i) {
    sw += w[i];
    sd += w[i] * normal.dot(pts[i]);
  }
  return Eigen::Vector3d(normal.x(), normal.y(), -sd / sw);
}

bool Intersect(const Eigen::Vector3d& l1, const Eigen::Vector3d& l2, Eigen::Vector2d* p) {
  const Eigen::Vector3d x = l1.cross(l2);
  if (std::abs(x.z()) < 1e-12) return false;
  *p = x.head<2>() / x.z();
  return true;
}

}  // namespace

bool RefineQuadCorners(const cv::Mat& gray, const QuadRefineOptions& options, Quad* quad,
                       QuadEdges* edges, const Camera* camera, const Eigen::Vector2d& roi_offset) {
  // With a camera, lines are fitted where they are straight (LineFitFrame).
  const LineFitFrame frame(camera, roi_offset);
  auto to_fit = [&](const Eigen::Vector2d& p, Eigen::Vector2d* v) { return frame.ToFit(p, v); };
  auto from_fit = [&](const Eigen::Vector2d& v, Eigen::Vector2d* p) { return frame.FromFit(v, p); };
  const Quad initial = *quad;
  Quad current = *quad;
  double min_side = 1e30;
  for (int i = 0; i < 4; ++i)
    min_side = std::min(min_side, (current[(i + 1) % 4] - current[i]).norm());
  if (!(min_side > 2.0)) return false;

  QuadEdges found;
  std::vector<double> spreads;
  for (int iteration = 0; iteration < std::max(1, options.iterations); ++iteration) {
    double sum_r2 = 0.0;
    int count = 0;
    spreads.clear();
    for (int side = 0; side < 4; ++side) {
      const Eigen::Vector2d a = current[side];
      const Eigen::Vector2d b = current[(side + 1) % 4];
      const double length = (b - a).norm();
      const Eigen::Vector2d dir = (b - a) / length;
      const Eigen::Vector2d outward(dir.y(), -dir.x());
      // Later iterations start from the fitted line: a narrower search.
      const double max_search = iteration == 0
                                    ? options.max_search_px
                                    : std::max(options.min_search_px, 0.6 * options.max_search_px);
      const double inner =
          std::clamp(options.inner_depth * length, options.min_search_px, max_search);
      const double outer =
          std::clamp(options.outer_depth * length, options.min_search_px, max_search);
      const int samples =
          std::clamp(static_cast<int>(options.samples_per_px * length), 8,
                     static_cast<int>(std::lround(60 * std::max(1.0, options.samples_per_px))));
      // The first iteration starts from the rough contour polygon: a coarser
      // step there (cheaper, and its wider gradient stencil is more robust to
      // noise; measured: more small tags survive refinement).
      const double step = iteration == 0 && options.iterations > 1 && options.coarse_first
                              ? 2.0 * options.step_px
                              : options.step_px;
      std::vector<Eigen::Vector2d> pts;  // in the fitting frame
      std::vector<Eigen::Vector2d> pixel_pts;
      std::vector<double> weights;
      pts.reserve(samples);
      weights.reserve(samples);
      // With a camera the side is straight between the undistorted corners:
      // sample along its distorted image (a curve), normal to the curve.
      Eigen::Vector2d va, vb;
      const bool curved = camera && to_fit(a, &va) && to_fit(b, &vb);
      Eigen::Vector2d fit_outward = outward;
      if (curved) fit_outward = Eigen::Vector2d((vb - va).y(), -(vb - va).x()).normalized();
      for (int k = 0; k < samples; ++k) {
        const double t = options.t_begin + (options.t_end - options.t_begin) * (k + 0.5) / samples;
        if (t > options.skip_begin && t < options.skip_end) continue;
        Eigen::Vector2d origin = a + t * length * dir;
        Eigen::Vector2d normal = outward;
        if (curved) {
          Eigen::Vector2d p0, p1;
          if (!from_fit(va + t * (vb - va), &p0) || !from_fit(va + (t + 0.01) * (vb - va), &p1)) {
            continue;
          }
          const Eigen::Vector2d tangent = (p1 - p0).normalized();
          origin = p0;
          normal = Eigen::Vector2d(tangent.y(), -tangent.x());
        }
        Eigen::Vector2d edge;
        double weight;
        Eigen::Vector2d fit_point;
        double spread = 0.0;
        if (LocateStepEdge(gray, origin, normal, inner, outer, step, options.min_gradient, &edge,
                           &weight, &spread) &&
            to_fit(edge, &fit_point)) {
          pts.push_back(fit_point);
          pixel_pts.push_back(edge);
          weights.push_back(weight);
          spreads.push_back(spread);
        }
      }
      if (pts.size() < 4) return false;
      // With fixed directions only the offset is fitted, along the start
      // quad's side (in the fitting frame: `fit_outward` is its normal).
      auto fit = [&](const std::vector<Eigen::Vector2d>& p, const std::vector<double>& w) {
        return options.fixed_directions ? FitLineWithNormal(p, w, fit_outward)
                                        : FitLine(p, w, fit_outward);
      };
      Eigen::Vector3d line = fit(pts, weights);
      // One round of outlier rejection (dust, a neighbour's edge).
      std::vector<double> residuals(pts.size());
      for (size_t i = 0; i < pts.size(); ++i) {
        residuals[i] = std::abs(line.head<2>().dot(pts[i]) + line.z());
      }
      std::vector<double> sorted = residuals;
      std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
      const double limit = std::max(0.25, 3.0 * 1.4826 * sorted[sorted.size() / 2]);
      std::vector<Eigen::Vector2d> inliers, pixel_inliers;
      std::vector<double> inlier_weights;
      for (size_t i = 0; i < pts.size(); ++i) {
        if (residuals[i] <= limit) {
          inliers.push_back(pts[i]);
          pixel_inliers.push_back(pixel_pts[i]);
          inlier_weights.push_back(weights[i]);
        }
      }
      if (inliers.size() < 4) return false;
      if (inliers.size() < pts.size()) line = fit(inliers, inlier_weights);
      for (const Eigen::Vector2d& p : inliers) {
        const double r = line.head<2>().dot(p) + line.z();
        sum_r2 += r * r;
        ++count;
      }
      found.points[side] = std::move(pixel_inliers);
      found.lines[side] = line;
    }
    Quad next;
    for (int i = 0; i < 4; ++i) {
      Eigen::Vector2d corner;
      if (!Intersect(found.lines[(i + 3) % 4], found.lines[i], &corner)) return false;
      if (!from_fit(corner, &next[i])) return false;
    }
    found.rms_px = count > 0 ? std::sqrt(sum_r2 / count) : 0.0;
    if (!spreads.empty()) {
      std::nth_element(spreads.begin(), spreads.begin() + spreads.size() / 2, spreads.end());
      found.gradient_spread_px = spreads[spreads.size() / 2];
    }
    current = next;
  }
  for (int i = 0; i < 4; ++i) {
    if ((current[i] - initial[i]).norm() > std::max(1.5, options.max_corner_shift * min_side)) {
      return false;
    }
  }
  if (QuadSignedArea(current) <= 0.0) return false;
  if (camera) {
    // Every corner must survive the round trip through the lens model (it
    // folds over near the border of some calibrations).
    for (const Eigen::Vector2d& p : current) {
      Eigen::Vector2d v, back;
      if (!to_fit(p, &v) || !from_fit(v, &back) || (back - p).norm() > 0.05) return false;
    }
  }
  *quad = current;
  if (edges) *edges = std::move(found);
  return true;
}

}  // namespace kerf
