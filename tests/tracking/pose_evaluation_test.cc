#include "server/tracking/pose_evaluation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "tests/support/test_env.h"

namespace kerf {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A tool-like ground truth: 300 frames at 30 fps moving along x and turning.
std::vector<EvalPose> GroundTruth(int n = 300) {
  std::vector<EvalPose> gt;
  for (int i = 0; i < n; ++i) {
    EvalPose p;
    p.timestamp = 100.0 + i / 30.0;
    const double s = i / double(n);
    p.T.linear() = (Eigen::AngleAxisd(0.3 * std::sin(2 * kPi * s), Eigen::Vector3d::UnitZ()) *
                    Eigen::AngleAxisd(0.2 * s, Eigen::Vector3d::UnitX()))
                       .toRotationMatrix();
    p.T.translation() = Eigen::Vector3d(0.6 * s, 0.05 * std::sin(4 * kPi * s), 0.15 + 0.02 * s);
    gt.push_back(p);
  }
  return gt;
}

TEST(PoseEvaluation, ErrorStatsOfKnownValues) {
  const ErrorStats s = ComputeErrorStats({5, 1, 4, 2, 3});
  EXPECT_EQ(s.count, 5);
  EXPECT_DOUBLE_EQ(s.mean, 3.0);
  EXPECT_DOUBLE_EQ(s.median, 3.0);
  EXPECT_DOUBLE_EQ(s.q1, 2.0);
  EXPECT_DOUBLE_EQ(s.q3, 4.0);
  EXPECT_DOUBLE_EQ(s.iqr, 2.0);
  EXPECT_DOUBLE_EQ(s.max, 5.0);
  EXPECT_NEAR(s.std, std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(s.rmse, std::sqrt(11.0), 1e-12);
  EXPECT_EQ(ComputeErrorStats({}).count, 0);
}

// The estimate lives in another map frame (a rigid offset), has 0.1 mm noise
// per axis and loses 20 frames: alignment must undo the offset, the error
// must be the noise, and CFV must count exactly the lost frames.
TEST(PoseEvaluation, AlignmentErrorAndCoveragePerFifth) {
  const auto gt = GroundTruth();
  Rigid3d T_map_gt = Rigid3d::Identity();
  T_map_gt.linear() =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T_map_gt.translation() = Eigen::Vector3d(0.3, -0.2, 0.1);
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 1e-4);
  std::vector<EvalPose> est;
  for (size_t i = 0; i < gt.size(); ++i) {
    if (i >= 100 && i < 120) continue;  // lost
    EvalPose p = gt[i];
    p.T = T_map_gt * gt[i].T;
    p.T.translation() += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    p.timestamp += 0.001;       // a small clock offset, within the association tolerance
    p.tags = (i < 30) ? 2 : 6;  // the first second sees few tags: not used to align
    est.push_back(p);
  }
  // Operation 0 spans frames [60, 209]: its fifths are 30 frames each, the
  // lost frames 100..119 fall in its second fifth (frames 90..119).
  std::vector<Operation> ops = {{"drill", gt[60].timestamp, gt[209].timestamp}};
  PoseEvaluation e;
  ASSERT_TRUE(EvaluatePoses({}, est, gt, ops, &e).ok());
  const OperationEvaluation& seq = e.sequence;
  EXPECT_EQ(seq.gt_frames, 300);
  EXPECT_EQ(seq.tracked_frames, 280);
  EXPECT_EQ(seq.alignment_frames, 250);
  EXPECT_TRUE(seq.aligned);
  // The centres span 0.6 m x 0.1 m x 0.02 m: position noise leaves ~0.01° of
  // alignment error (Umeyama on centres, as the paper does).
  EXPECT_TRUE(seq.T_gt_est.isApprox(T_map_gt.inverse(), 1e-3));
  // |noise| of a 3D Gaussian with sigma 0.1 mm has mean 0.16 mm.
  EXPECT_NEAR(seq.position_mm.mean, 0.16, 0.03);
  EXPECT_LT(seq.rotation_deg.max, 0.05);  // no rotation noise; alignment only
  EXPECT_NEAR(seq.coverage_percent, 100.0 * 280 / 300, 1e-9);
  ASSERT_EQ(e.operations.size(), 1u);
  const OperationEvaluation& op = e.operations[0];
  EXPECT_EQ(op.gt_frames, 150);
  EXPECT_DOUBLE_EQ(op.cfv_percent[0], 100.0);
  EXPECT_NEAR(op.cfv_percent[1], 100.0 * 10 / 30, 1e-9);  // frames 90..119
  EXPECT_DOUBLE_EQ(op.cfv_percent[2], 100.0);
  EXPECT_DOUBLE_EQ(op.cfv_percent[3], 100.0);
  EXPECT_DOUBLE_EQ(op.cfv_percent[4], 100.0);
  EXPECT_NEAR(op.tags.mean, 6.0, 1e-12);

  // Without alignment the map offset is the error.
  PoseEvaluationOptions no_align;
  no_align.align = false;
  ASSERT_TRUE(EvaluatePoses(no_align, est, gt, {}, &e).ok());
  EXPECT_GT(e.sequence.position_mm.mean, 100.0);
}

// A straight plunge: camera centres on a line. Umeyama on centres alone is
// degenerate; the orientation points make the fit well-posed.
TEST(PoseEvaluation, CollinearTrajectoryStillAligns) {
  std::vector<EvalPose> gt, est;
  Rigid3d offset = Rigid3d::Identity();
  offset.linear() = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  offset.translation() = Eigen::Vector3d(0.01, 0.02, 0.03);
  for (int i = 0; i < 60; ++i) {
    EvalPose p;
    p.timestamp = i / 30.0;
    p.T.translation() = Eigen::Vector3d(0, 0, 0.3 - 0.003 * i);
    gt.push_back(p);
    p.T = offset * p.T;
    est.push_back(p);
  }
  PoseEvaluation e;
  ASSERT_TRUE(EvaluatePoses({}, est, gt, {}, &e).ok());
  EXPECT_TRUE(e.sequence.aligned);
  EXPECT_LT(e.sequence.position_mm.max, 1e-6);
  EXPECT_LT(e.sequence.rotation_deg.max, 1e-6);
}

TEST(PoseEvaluation, BadInput) {
  PoseEvaluation e;
  EXPECT_FALSE(EvaluatePoses({}, GroundTruth(), {}, {}, &e).ok());
  auto est = GroundTruth();
  est[3].T.translation().x() = std::nan("");
  const Status s = EvaluatePoses({}, est, GroundTruth(), {}, &e);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("non-finite"), std::string::npos);
  // No estimate at all: zero coverage, not an error.
  ASSERT_TRUE(EvaluatePoses({}, {}, GroundTruth(), {}, &e).ok());
  EXPECT_EQ(e.sequence.tracked_frames, 0);
  EXPECT_EQ(e.sequence.coverage_percent, 0.0);
}

TEST(PoseEvaluation, OperationsCsv) {
  const auto dir = testing::TempDir();
  const std::string good = (dir / "ops.csv").string();
  std::ofstream(good) << "# drill then saw\nname,start,end,note\ndrill 1,100.0,104.5,x\n"
                         "saw,105,109.25,\n";
  std::vector<Operation> ops;
  ASSERT_TRUE(ReadOperationsCsv(good, &ops).ok());
  ASSERT_EQ(ops.size(), 2u);
  EXPECT_EQ(ops[0].name, "drill 1");
  EXPECT_DOUBLE_EQ(ops[0].end, 104.5);
  EXPECT_DOUBLE_EQ(ops[1].start, 105.0);

  const std::string no_header = (dir / "bad1.csv").string();
  std::ofstream(no_header) << "a,b,c\n1,2,3\n";
  Status s = ReadOperationsCsv(no_header, &ops);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("bad1.csv:1"), std::string::npos) << s.message();

  const std::string bad_number = (dir / "bad2.csv").string();
  std::ofstream(bad_number) << "op,t_start,t_end\nx,1.0,abc\n";
  s = ReadOperationsCsv(bad_number, &ops);
  EXPECT_NE(s.message().find("bad2.csv:2"), std::string::npos) << s.message();

  const std::string reversed = (dir / "bad3.csv").string();
  std::ofstream(reversed) << "name,start,end\nx,5,1\n";
  EXPECT_FALSE(ReadOperationsCsv(reversed, &ops).ok());
  EXPECT_FALSE(ReadOperationsCsv((dir / "missing.csv").string(), &ops).ok());
}

TEST(PoseEvaluation, PlotsArePngs) {
  auto est = GroundTruth();
  est.erase(est.begin() + 50, est.begin() + 70);
  PoseEvaluation e;
  ASSERT_TRUE(EvaluatePoses({}, est, GroundTruth(), {{"cut/1", 101, 105}}, &e).ok());
  std::vector<std::string> paths;
  const std::string prefix = (testing::TempDir() / "eval_").string();
  ASSERT_TRUE(WriteEvaluationPlots(e, prefix, &paths).ok());
  ASSERT_EQ(paths.size(), 4u);
  EXPECT_EQ(paths[2], prefix + "cut_1_error.png");
  for (const std::string& p : paths) {
    const cv::Mat img = cv::imread(p);
    EXPECT_FALSE(img.empty()) << p;
  }
  EXPECT_FALSE(WriteEvaluationPlots(e, "/nonexistent-dir/x_").ok());
}

}  // namespace
}  // namespace kerf
