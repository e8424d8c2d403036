#include "server/core/geometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace kerf {
namespace {

Eigen::Matrix3d RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  return q.toRotationMatrix();
}

TEST(Geometry, QuaternionXYZWOrderAtTheBoundary) {
  // 90 degrees about z: (x,y,z,w) = (0,0,sin45,cos45).
  const double h = std::sqrt(0.5);
  const Rigid3d T = RigidFromTranslationQuaternionXYZW({1, 2, 3}, {0, 0, h, h});
  const Eigen::Vector3d p = T * Eigen::Vector3d(1, 0, 0);
  EXPECT_NEAR(p.x(), 1.0, 1e-12);
  EXPECT_NEAR(p.y(), 3.0, 1e-12);
  EXPECT_NEAR(p.z(), 3.0, 1e-12);
  const auto q = QuaternionXYZW(T);
  EXPECT_NEAR(q[0], 0.0, 1e-12);
  EXPECT_NEAR(q[1], 0.0, 1e-12);
  EXPECT_NEAR(q[2], h, 1e-12);
  EXPECT_NEAR(q[3], h, 1e-12);
}

TEST(Geometry, QuaternionIsNormalisedAndWNonNegative) {
  // Unnormalised and with negative w: same rotation as (0,0,-h,-h)/2 -> w >= 0.
  const Rigid3d T = RigidFromTranslationQuaternionXYZW({0, 0, 0}, {0, 0, -2, -2});
  const auto q = QuaternionXYZW(T);
  const double h = std::sqrt(0.5);
  EXPECT_NEAR(q[2], h, 1e-12);
  EXPECT_NEAR(q[3], h, 1e-12);
  EXPECT_NEAR((T.rotation().transpose() * T.rotation() - Eigen::Matrix3d::Identity()).norm(), 0,
              1e-12);
}

TEST(Geometry, AngleAxisRoundTripIncludingNearZeroAndNearPi) {
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  for (double angle : {0.0, 1e-12, 1e-7, 0.3, 2.0, std::numbers::pi - 1e-9, std::numbers::pi}) {
    for (int i = 0; i < 20; ++i) {
      const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
      const Eigen::Vector3d w = angle * axis;
      const Eigen::Matrix3d R = RotationFromAngleAxis(w);
      const Eigen::Matrix3d R_eigen = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
      EXPECT_LT((R - R_eigen).norm(), 1e-12);
      const Eigen::Vector3d w_back = AngleAxisFromRotation(R);
      EXPECT_LT((RotationFromAngleAxis(w_back) - R).norm(), 1e-12);
      EXPECT_LE(w_back.norm(), std::numbers::pi + 1e-12);
      if (angle < 3.0) {
        EXPECT_LT((w_back - w).norm(), 1e-10) << "angle " << angle;
      }
    }
  }
}

TEST(Geometry, RotationAngleBetween) {
  std::mt19937 rng(2);
  for (double angle : {0.0, 1e-9, 0.01, 1.0, 3.0, std::numbers::pi}) {
    const Eigen::Matrix3d R_a = RandomRotation(rng);
    const Eigen::Matrix3d R_b =
        R_a * Eigen::AngleAxisd(angle, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    EXPECT_NEAR(RotationAngleBetween(R_a, R_b), angle, 1e-9);
    EXPECT_NEAR(RotationAngleBetween(R_b, R_a), angle, 1e-9);
  }
}

TEST(Geometry, InterpolateEndpointsMidpointAndExtrapolation) {
  Rigid3d a = Rigid3d::Identity();
  Rigid3d b = Rigid3d::Identity();
  b.linear() = Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  b.translation() = Eigen::Vector3d(2, 0, 0);
  for (double alpha : {-0.5, 0.0, 0.25, 0.5, 1.0, 1.5}) {
    const Rigid3d T = Interpolate(a, b, alpha);
    const Eigen::Matrix3d expected =
        Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    EXPECT_LT((T.rotation() - expected).norm(), 1e-12) << alpha;
    EXPECT_NEAR(T.translation().x(), 2.0 * alpha, 1e-12);
  }
}

TEST(Geometry, InterpolateTakesTheShorterArc) {
  // 350 degrees about x is -10 degrees: the midpoint is at -5 degrees.
  Rigid3d a = Rigid3d::Identity();
  Rigid3d b = Rigid3d::Identity();
  b.linear() = Eigen::AngleAxisd(350.0 * std::numbers::pi / 180.0, Eigen::Vector3d::UnitX())
                   .toRotationMatrix();
  const Rigid3d mid = Interpolate(a, b, 0.5);
  const Eigen::Matrix3d expected =
      Eigen::AngleAxisd(-5.0 * std::numbers::pi / 180.0, Eigen::Vector3d::UnitX())
          .toRotationMatrix();
  EXPECT_LT((mid.rotation() - expected).norm(), 1e-12);
}

TEST(Geometry, InterpolateMatchesEigenSlerpForRandomPoses) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 50; ++i) {
    Rigid3d a = Rigid3d::Identity(), b = Rigid3d::Identity();
    a.linear() = RandomRotation(rng);
    b.linear() = RandomRotation(rng);
    const double alpha = u(rng);
    Eigen::Quaterniond qa(a.rotation()), qb(b.rotation());
    const Eigen::Matrix3d expected = qa.slerp(alpha, qb).toRotationMatrix();
    EXPECT_LT((Interpolate(a, b, alpha).rotation() - expected).norm(), 1e-9);
  }
}

class UmeyamaTest : public ::testing::TestWithParam<bool> {};

TEST_P(UmeyamaTest, RecoversKnownTransformExactlyAndUnderNoise) {
  const bool with_scale = GetParam();
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, 1e-4);
  for (int trial = 0; trial < 20; ++trial) {
    Sim3d truth;
    truth.rotation = RandomRotation(rng);
    truth.translation = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 5.0;
    truth.scale = with_scale ? 0.5 + 2.0 * (u(rng) + 1.0) : 1.0;
    std::vector<Eigen::Vector3d> src, dst, dst_noisy;
    for (int i = 0; i < 30; ++i) {
      src.emplace_back(u(rng), u(rng), u(rng));
      dst.push_back(truth * src.back());
      dst_noisy.push_back(dst.back() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    }
    Sim3d fit;
    ASSERT_TRUE(UmeyamaFit(src, dst, with_scale, &fit));
    EXPECT_NEAR(fit.scale, truth.scale, 1e-10);
    EXPECT_LT((fit.rotation - truth.rotation).norm(), 1e-10);
    EXPECT_LT((fit.translation - truth.translation).norm(), 1e-9);
    EXPECT_NEAR(fit.rotation.determinant(), 1.0, 1e-12);

    ASSERT_TRUE(UmeyamaFit(src, dst_noisy, with_scale, &fit));
    // 0.1 mm noise on 30 points spread over 2 m: well under a milliradian.
    EXPECT_LT(RotationAngleBetween(fit.rotation, truth.rotation), 1e-3);
    EXPECT_NEAR(fit.scale, truth.scale, 1e-3 * truth.scale);
    double rms = 0.0;
    for (size_t i = 0; i < src.size(); ++i) rms += (fit * src[i] - dst_noisy[i]).squaredNorm();
    EXPECT_LT(std::sqrt(rms / src.size()), 3e-4);
  }
}

TEST_P(UmeyamaTest, ThreePointsArePlanarButEnough) {
  Sim3d truth;
  truth.rotation = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  truth.translation = Eigen::Vector3d(0.1, -0.2, 0.3);
  truth.scale = GetParam() ? 1.7 : 1.0;
  std::vector<Eigen::Vector3d> src = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, dst;
  for (const auto& p : src) dst.push_back(truth * p);
  Sim3d fit;
  ASSERT_TRUE(UmeyamaFit(src, dst, GetParam(), &fit));
  EXPECT_LT((fit.rotation - truth.rotation).norm(), 1e-12);
  EXPECT_NEAR(fit.scale, truth.scale, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(RigidAndSimilarity, UmeyamaTest, ::testing::Bool());

TEST(Umeyama, RejectsDegenerateInput) {
  Sim3d fit;
  const std::vector<Eigen::Vector3d> two = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_FALSE(UmeyamaFit(two, two, false, &fit));
  const std::vector<Eigen::Vector3d> collinear = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {5, 5, 5}};
  EXPECT_FALSE(UmeyamaFit(collinear, collinear, true, &fit));
  const std::vector<Eigen::Vector3d> same = {{1, 1, 1}, {1, 1, 1}, {1, 1, 1}};
  EXPECT_FALSE(UmeyamaFit(same, same, false, &fit));
  const std::vector<Eigen::Vector3d> tri = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  EXPECT_FALSE(UmeyamaFit(tri, two, false, &fit));  // size mismatch
  std::vector<Eigen::Vector3d> nan = tri;
  nan[1].x() = std::nan("");
  EXPECT_FALSE(UmeyamaFit(nan, tri, false, &fit));
}

TEST(Umeyama, ReflectedPointSetGivesAProperRotation) {
  // dst is a mirror image of src: the best rotation must still have det +1.
  const std::vector<Eigen::Vector3d> src = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  std::vector<Eigen::Vector3d> dst;
  for (const auto& p : src) dst.emplace_back(p.x(), p.y(), -p.z());
  Sim3d fit;
  ASSERT_TRUE(UmeyamaFit(src, dst, false, &fit));
  EXPECT_NEAR(fit.rotation.determinant(), 1.0, 1e-12);
}

TEST(Sim3d, RigidDropsScale) {
  Sim3d s;
  s.scale = 3.0;
  s.rotation = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()).toRotationMatrix();
  s.translation = Eigen::Vector3d(1, 2, 3);
  const Rigid3d T = s.Rigid();
  EXPECT_LT((T.rotation() - s.rotation).norm(), 1e-15);
  EXPECT_LT((T.translation() - s.translation).norm(), 1e-15);
}

}  // namespace
}  // namespace kerf
