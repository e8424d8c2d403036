#include "tools/synth/procedural.h"

#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <random>

namespace kerf::synth {
namespace {

uint64_t Hash(uint64_t x) {
  x ^= x >> 33;
  x *= 0xff51afd7ed558ccdULL;
  x ^= x >> 33;
  x *= 0xc4ceb9fe1a85ec53ULL;
  x ^= x >> 33;
  return x;
}

double Lattice(int64_t i, int64_t j, uint64_t seed) {
  const uint64_t h = Hash(static_cast<uint64_t>(i) * 0x9E3779B97F4A7C15ULL ^
                          Hash(static_cast<uint64_t>(j) + seed * 0x632BE59BD9B4E019ULL));
  return static_cast<double>(h >> 11) / static_cast<double>(1ULL << 53);
}

double Smooth(double t) { return t * t * (3 - 2 * t); }

// atan2 to ~1e-3 rad (plenty for texture coordinates), without libm.
double FastAtan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  const double mx = std::max(ax, ay);
  if (mx == 0.0) return 0.0;
  const double a = std::min(ax, ay) / mx;
  const double s = a * a;
  double r = ((-0.0464964749 * s + 0.15931422) * s - 0.327622764) * s * a + a;
  if (ay > ax) r = std::numbers::pi / 2 - r;
  if (x < 0) r = std::numbers::pi - r;
  return y < 0 ? -r : r;
}

}  // namespace

cv::Mat ValueNoise(int width, int height, double cells, int octaves, uint64_t seed) {
  cv::Mat out(height, width, CV_32FC1, cv::Scalar(0));
  double amplitude = 1.0, total = 0.0;
  for (int o = 0; o < octaves; ++o) {
    const double scale = cells * (1 << o) / width;
    const int64_t period = static_cast<int64_t>(std::llround(cells * (1 << o)));
    for (int r = 0; r < height; ++r) {
      float* row = out.ptr<float>(r);
      const double y = r * scale;
      const int64_t j = static_cast<int64_t>(std::floor(y));
      const double fy = Smooth(y - j);
      for (int c = 0; c < width; ++c) {
        const double x = c * scale;
        const int64_t i = static_cast<int64_t>(std::floor(x));
        const double fx = Smooth(x - i);
        const int64_t i0 = i % period, i1 = (i + 1) % period;
        const double a = Lattice(i0, j, seed + o), b = Lattice(i1, j, seed + o);
        const double d = Lattice(i0, j + 1, seed + o), e = Lattice(i1, j + 1, seed + o);
        row[c] += static_cast<float>(
            amplitude * ((1 - fy) * ((1 - fx) * a + fx * b) + fy * ((1 - fx) * d + fx * e)));
      }
    }
    total += amplitude;
    amplitude *= 0.5;
  }
  out /= total;
  return out;
}

WoodTexture::WoodTexture(const Eigen::Vector3d& beam_size, uint64_t seed) : length_(beam_size.x()) {
  std::mt19937_64 rng(seed * 31 + 5);
  std::uniform_real_distribution<double> u(0, 1);
  // The pith: usually outside a sawn beam's section, or near a corner.
  const double angle = 2 * std::numbers::pi * u(rng);
  const double radius = (0.4 + 0.8 * u(rng)) * beam_size.y();
  pith_y_ = radius * std::cos(angle);
  pith_z_ = radius * std::sin(angle);
  ring_spacing_ = 0.003 + 0.003 * u(rng);
  base_ = 0.55 + 0.1 * u(rng);
  // Ring profile: light earlywood, a darker latewood band with soft edges.
  ring_lut_.resize(256);
  for (int i = 0; i < 256; ++i) {
    const double s = i / 256.0;
    const double late = std::exp(-std::pow((s - 0.8) / 0.08, 2));
    ring_lut_[i] = static_cast<float>(1.0 - 0.28 * late - 0.05 * s);
  }
  const int n = static_cast<int>(std::ceil(length_ * 1000)) + 2;
  wander_y_.resize(n);
  wander_z_.resize(n);
  const double p1 = 2 * std::numbers::pi * u(rng), p2 = 2 * std::numbers::pi * u(rng);
  for (int i = 0; i < n; ++i) {
    const double x = i * 0.001;
    wander_y_[i] =
        static_cast<float>(0.006 * std::sin(1.7 * x + p1) + 0.002 * std::sin(7.1 * x + p2));
    wander_z_[i] =
        static_cast<float>(0.006 * std::sin(1.3 * x + p2) + 0.002 * std::sin(5.3 * x + p1));
  }
  // Years: ring widths 0.5-1.7 x the mean, latewood contrast 0.5-1.3 x.
  {
    const double r_max = radius + beam_size.tail<2>().norm() + 0.05;
    const int n = static_cast<int>(r_max / 1e-4) + 2;
    ring_phase_.resize(n);
    ring_contrast_.resize(n);
    double year_start = 0.0, width = ring_spacing_ * (0.5 + 1.2 * u(rng)), contrast = 1.0;
    int year = 0;
    for (int i = 0; i < n; ++i) {
      const double r = i * 1e-4;
      while (r >= year_start + width) {
        year_start += width;
        ++year;
        width = ring_spacing_ * (0.5 + 1.2 * u(rng));
        contrast = 0.5 + 0.8 * u(rng);
      }
      ring_phase_[i] = static_cast<float>(year + (r - year_start) / width);
      ring_contrast_[i] = static_cast<float>(contrast);
    }
  }
  waves_ = ValueNoise(1024, 64, 48, 3, seed + 102);
  // Streaks: fine along x (long, thin), coarse across.
  streaks_ = ValueNoise(512, 256, 8, 4, seed + 101);
  stains_ = ValueNoise(256, 64, 4, 3, seed + 103);
  seed_ = seed;
  saw_period_ = 0.003 + 0.002 * u(rng);
  saw_phase_ = u(rng);

  // Knots: branch stubs from the pith aimed through the section (those that
  // miss it are invisible), 4-6 per metre, 5-18 mm across where they surface.
  pith_distance_ = radius;
  const int n_knots = static_cast<int>(std::ceil(length_ * (4 + 2 * u(rng))));
  for (int i = 0; i < n_knots; ++i) {
    Knot k;
    const double x0 = (u(rng) - 0.5) * length_;
    k.origin = Eigen::Vector3d(x0, pith_y_, pith_z_);
    const Eigen::Vector3d target(x0, (u(rng) - 0.5) * beam_size.y(),
                                 (u(rng) - 0.5) * beam_size.z());
    Eigen::Vector3d dir = target - k.origin;
    if (dir.norm() < 0.02)
      dir = Eigen::Vector3d(0, std::cos(6.28 * u(rng)), std::sin(6.28 * u(rng)));
    dir.normalize();
    dir.x() = 0.3 * (u(rng) - 0.5);  // branches leave the stem at a slant
    k.dir = dir.normalized();
    k.radius = 0.0025 + 0.0065 * u(rng);
    k.darkness = 0.35 + 0.25 * u(rng);
    knots_.push_back(k);
  }
  const int buckets = static_cast<int>(std::ceil(length_ / 0.05)) + 1;
  knot_bucket_.resize(buckets);
  const double reach = pith_distance_ + beam_size.tail<2>().norm();
  for (size_t i = 0; i < knots_.size(); ++i) {
    const Knot& k = knots_[i];
    const double spread = std::abs(k.dir.x()) * reach + 4 * k.radius * (1 + reach / pith_distance_);
    const int b0 = std::max(0, static_cast<int>((k.origin.x() - spread + length_ / 2) / 0.05));
    const int b1 =
        std::min(buckets - 1, static_cast<int>((k.origin.x() + spread + length_ / 2) / 0.05));
    for (int b = b0; b <= b1; ++b) knot_bucket_[b].push_back(static_cast<int>(i));
  }
}

float WoodTexture::Albedo(const Eigen::Vector3d& p) const {
  const double xi = std::clamp((p.x() + length_ / 2) * 1000.0, 0.0, wander_y_.size() - 1.0);
  const int k = static_cast<int>(xi);
  const double dy = p.y() - pith_y_ - wander_y_[k];
  const double dz = p.z() - pith_z_ - wander_z_[k];
  double r = std::sqrt(dy * dy + dz * dz);

  // Knots: inside, the branch's own dark wood and rings; around, the stem's
  // rings bulge (the growth rings flow around a branch).
  double knot_factor = 1.0;
  const int bucket = std::clamp(static_cast<int>((p.x() + length_ / 2) / 0.05), 0,
                                static_cast<int>(knot_bucket_.size()) - 1);
  for (int i : knot_bucket_[bucket]) {
    const Knot& kn = knots_[i];
    const Eigen::Vector3d v = p - kn.origin;
    const double along = v.dot(kn.dir);
    if (along <= 0) continue;
    const double d = (v - along * kn.dir).norm();
    const double kr = kn.radius * (0.3 + 0.7 * along / pith_distance_);  // a cone from the pith
    if (d < kr) {
      const double q = d / kr;
      const double rings = 0.5 + 0.5 * std::cos(2 * std::numbers::pi * d / 0.0012);
      const double rim = std::exp(-std::pow((q - 0.93) / 0.05, 2));  // the dark bark line
      knot_factor = std::min(knot_factor, (1.0 - kn.darkness) * (0.85 + 0.15 * rings) *
                                              (1.0 - 0.5 * rim) * (0.8 + 0.2 * q));
    } else if (d < 4 * kr) {
      r += 0.8 * kr * std::exp(-std::pow(d / kr - 1.0, 2));
      knot_factor = std::min(knot_factor, 1.0 - 0.12 * std::exp(-2.0 * (d / kr - 1.0)));
    }
  }

  // Streak lookup: long along x, indexed across by the angle around the pith.
  const double ang = FastAtan2(dz, dy) / (2 * std::numbers::pi) + 0.5;
  const double along = (p.x() + length_ / 2) / 2.0;  // the streak texture spans 2 m along x
  const int sc = static_cast<int>((along - std::floor(along)) * 511.999);
  const int sr = static_cast<int>(ang * 255.999);
  // Rings wobble by up to ~1 mm over a few cm (real stems are not cylinders).
  r += 0.002 * (waves_.at<float>(sr / 4, (sc * 2) % 1024) - 0.5);
  const int ri = std::clamp(static_cast<int>(r * 1e4), 0, static_cast<int>(ring_phase_.size()) - 1);
  const double phase = ring_phase_[ri];
  const float late = 1.0f - ring_lut_[static_cast<int>((phase - std::floor(phase)) * 255.999)];
  const float ring = 1.0f - late * ring_contrast_[ri];
  const float streak = streaks_.at<float>(sr, sc);
  const float stain = stains_.at<float>(sr / 4, sc / 2);

  // Flecks (resin, pores, dirt): at most one ellipsoid per 8 x 4 x 4 mm
  // cell, long along the grain, soft-edged (no sub-pixel aliasing at 0.5 mm
  // per pixel).
  double fleck = 1.0;
  {
    constexpr double cx = 0.008, cyz = 0.004;
    const int64_t ix = static_cast<int64_t>(std::floor(p.x() / cx));
    const int64_t iy = static_cast<int64_t>(std::floor(p.y() / cyz));
    const int64_t iz = static_cast<int64_t>(std::floor(p.z() / cyz));
    const uint64_t h = Hash(Hash(static_cast<uint64_t>(ix) * 0x9E3779B97F4A7C15ULL ^
                                 static_cast<uint64_t>(iy) * 0xC2B2AE3D27D4EB4FULL) ^
                            static_cast<uint64_t>(iz) * 0x165667B19E3779F9ULL ^ seed_);
    auto unit = [&](int k) { return static_cast<double>((h >> (8 * k)) & 0xFF) / 255.0; };
    if (unit(0) < 0.09) {
      const double rx = 0.0010 + 0.0025 * unit(1), ryz = 0.0004 + 0.0008 * unit(2);
      const double ox = ix * cx + rx + (cx - 2 * rx) * unit(3);
      const double oy = iy * cyz + ryz + (cyz - 2 * ryz) * unit(4);
      const double oz = iz * cyz + ryz + (cyz - 2 * ryz) * unit(5);
      const double q = std::pow((p.x() - ox) / rx, 2) + std::pow((p.y() - oy) / ryz, 2) +
                       std::pow((p.z() - oz) / ryz, 2);
      if (q < 1.0) {
        const double strength = unit(6) < 0.15 ? -0.15 : 0.15 + 0.3 * unit(7);  // resin is light
        fleck = 1.0 - strength * Smooth(std::min(1.0, 2.0 * (1.0 - q)));
      }
    }
  }
  // Saw marks: faint bands across the grain, slightly slanted, fading in
  // and out with the stains.
  const double saw_phase = (p.x() + 0.08 * (p.y() + p.z())) / saw_period_ + saw_phase_;
  const double saw = 0.05 * (stain - 0.2) * std::sin(2 * std::numbers::pi * saw_phase);

  return static_cast<float>(base_ * ring * (0.85 + 0.3 * streak) * (0.9 + 0.2 * stain) *
                            knot_factor * fleck * (1.0 + saw));
}

cv::Mat MakeFloorTexture(uint64_t seed) {
  const int n = 1024;  // 8 m: ~8 mm texels
  cv::Mat noise = ValueNoise(n, n, 32, 5, seed + 7);
  cv::Mat stains = ValueNoise(n, n, 6, 3, seed + 8);
  cv::Mat out(n, n, CV_8UC1);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      double v = 0.45 + 0.25 * (noise.at<float>(r, c) - 0.5) -
                 0.2 * std::max(0.0, stains.at<float>(r, c) - 0.6);
      if (r % 64 < 1 || c % 64 < 1) v *= 0.6;  // expansion joints every 0.5 m
      out.at<uint8_t>(r, c) = cv::saturate_cast<uint8_t>(255 * v);
    }
  }
  return out;
}

cv::Mat MakeWallPanorama(uint64_t seed) {
  const int w = 2048, h = 1024;
  cv::Mat noise = ValueNoise(w, h, 128, 3, seed + 11);
  std::mt19937_64 rng(seed + 12);
  std::uniform_real_distribution<double> u(0, 1);
  cv::Mat out(h, w, CV_8UC1);
  std::vector<double> plank(w / 24 + 1);
  for (double& p : plank) p = 0.35 + 0.25 * u(rng);
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      double v = plank[c / 24] + 0.15 * (noise.at<float>(r, c) - 0.5);
      if (c % 24 == 0) v *= 0.5;                                // plank seams
      if (r > h * 0.3 && r < h * 0.5 && (r % 90) < 6) v = 0.2;  // shelves
      if (r < h * 0.25) v = 0.7 + 0.1 * noise.at<float>(r, c);  // ceiling lights / sky
      out.at<uint8_t>(r, c) = cv::saturate_cast<uint8_t>(255 * v);
    }
  }
  // A few dark tool silhouettes and bright windows.
  for (int i = 0; i < 14; ++i) {
    const int x = static_cast<int>(u(rng) * (w - 80));
    const int y = static_cast<int>(h * (0.3 + 0.25 * u(rng)));
    const cv::Rect rect(x, y, 20 + static_cast<int>(60 * u(rng)),
                        20 + static_cast<int>(60 * u(rng)));
    out(rect & cv::Rect(0, 0, w, h)).setTo(i % 3 == 0 ? 240 : 40);
  }
  return out;
}

}  // namespace kerf::synth
