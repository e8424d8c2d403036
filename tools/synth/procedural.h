// Procedural textures of the workshop: wood for the beam (a solid texture, so
// cut faces show the right grain), a concrete floor and the surrounding
// walls. All deterministic for a seed.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace kerf::synth {

// Smooth value noise in [0, 1] on a w x h grid with `cells` lattice cells
// across the width, summed over `octaves` (each twice as fine, half as
// strong). Tileable horizontally.
cv::Mat ValueNoise(int width, int height, double cells, int octaves, uint64_t seed);

// Wood albedo in the beam frame: growth rings around a pith line running
// roughly along x (outside or inside the section), a wandering pith, grain
// streaks, and what makes sawn timber trackable at 15-40 cm: knots (branch
// stubs running out of the pith, dark, with the rings bending around them),
// flecks (resin, pores, dirt; 1-4 mm, elongated along the grain) and faint
// saw marks across the grain. Without the last three the grain is nearly
// one-dimensional and ORB finds few corners on it (docs/mapping.md).
class WoodTexture {
 public:
  WoodTexture() = default;
  WoodTexture(const Eigen::Vector3d& beam_size, uint64_t seed);
  // Albedo in [0, 1] at a point of the beam (beam frame, metres).
  float Albedo(const Eigen::Vector3d& p) const;

 private:
  double length_ = 1.0;
  double pith_y_ = 0.0, pith_z_ = 0.0;
  double ring_spacing_ = 0.004;
  std::vector<float> ring_lut_;  // one growth ring's profile
  // Years differ: phase (ring count) and contrast as a function of the
  // distance from the pith, in 0.1 mm steps.
  std::vector<float> ring_phase_, ring_contrast_;
  cv::Mat waves_;                           // CV_32F: ring wobble over (x, angle)
  std::vector<float> wander_y_, wander_z_;  // pith offset along x (1 mm steps)
  cv::Mat streaks_;                         // CV_32F: colour streaks over (x, angle)
  cv::Mat stains_;                          // CV_32F: coarse 2-D colour variation
  double base_ = 0.6;
  // Knots: a branch stub from the pith at x0, direction `dir` (unit), radius
  // growing from the pith outwards; bucketed by x for lookup.
  struct Knot {
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // on the pith
    Eigen::Vector3d dir = Eigen::Vector3d::UnitY();
    double radius = 0.01;  // at the beam's surface distance from the pith
    double darkness = 0.5;
  };
  std::vector<Knot> knots_;
  std::vector<std::vector<int>> knot_bucket_;  // knots whose influence reaches x in each 5 cm
  double pith_distance_ = 0.1;                 // pith to the section centre
  uint64_t seed_ = 0;
  double saw_period_ = 0.004, saw_phase_ = 0.0;
};

// The floor (texture over 8 m x 8 m, 8 mm texels) and the walls (an
// equirectangular panorama) as 8-bit images.
cv::Mat MakeFloorTexture(uint64_t seed);
cv::Mat MakeWallPanorama(uint64_t seed);

}  // namespace kerf::synth
