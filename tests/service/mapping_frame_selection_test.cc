// The frames in front of a live mapping session's worker
// (server/service/engine/mapping_frame_selection.h): while the worker keeps
// up nothing is left out; when it falls behind, the frames that add the
// least view go first (a camera held still), not the oldest (which cut a
// stretch out of the sweep).
#include "server/service/engine/mapping_frame_selection.h"

#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <set>

namespace kerf::service {
namespace {

// A 320x180 frame showing a bright square at `x` (the view moves with x).
Frame SquareAt(uint64_t seq, int x) {
  auto image = std::make_shared<cv::Mat>(180, 320, CV_8UC3, cv::Scalar(40, 40, 40));
  cv::rectangle(*image, cv::Rect(x, 60, 60, 60), cv::Scalar(230, 230, 230), cv::FILLED);
  Frame f;
  f.seq = seq;
  f.payload = image;
  return f;
}

std::vector<uint64_t> Drain(MappingFrameSelection* selection) {
  selection->Close();
  std::vector<uint64_t> seqs;
  while (auto f = selection->Pop(std::chrono::milliseconds(0))) seqs.push_back(f->seq);
  return seqs;
}

TEST(MappingFrameSelection, KeepsEveryFrameWhileTheWorkerKeepsUp) {
  MappingFrameSelection selection(4);
  for (uint64_t i = 0; i < 20; ++i) {
    ASSERT_TRUE(selection.Push(SquareAt(i, static_cast<int>(i))));
    auto f = selection.Pop(std::chrono::milliseconds(0));
    ASSERT_TRUE(f);
    EXPECT_EQ(f->seq, i);
  }
  EXPECT_EQ(selection.received(), 20u);
  EXPECT_EQ(selection.left_out(), 0u);
}

TEST(MappingFrameSelection, LeavesOutTheStillFramesFirstAndKeepsTheEnds) {
  // 0-9: the camera moves (the square walks 20 px a frame); 10-29: held
  // still; 30-39: moves again. Nobody pops: the buffer of 24 must drop 16.
  MappingFrameSelection selection(24);
  uint64_t seq = 0;
  for (int i = 0; i < 10; ++i) selection.Push(SquareAt(seq++, 20 * i));
  for (int i = 0; i < 20; ++i) selection.Push(SquareAt(seq++, 200));
  for (int i = 0; i < 10; ++i) selection.Push(SquareAt(seq++, 200 - 20 * i));
  EXPECT_EQ(selection.left_out(), 16u);
  const std::vector<uint64_t> kept = Drain(&selection);
  ASSERT_EQ(kept.size(), 24u);
  EXPECT_EQ(kept.front(), 0u);  // the sweep's start
  EXPECT_EQ(kept.back(), 39u);  // and its newest frame
  int moving = 0, still = 0;
  for (uint64_t s : kept) (s >= 10 && s < 30 ? still : moving)++;
  // Every moving frame is kept (they all add view); the still stretch is
  // thinned to what is left.
  EXPECT_EQ(moving, 20);
  EXPECT_EQ(still, 4);
  // Drop-oldest would have kept 16..39: the first moving stretch lost.
}

TEST(MappingFrameSelection, ThinsEvenlyWhenEveryFrameAddsView) {
  // A steady pan: all frames differ alike, so what is kept stays spread over
  // the sweep (no gap of more than a few frames), not just its end.
  MappingFrameSelection selection(10);
  for (uint64_t i = 0; i < 40; ++i) selection.Push(SquareAt(i, static_cast<int>(6 * i)));
  const std::vector<uint64_t> kept = Drain(&selection);
  ASSERT_EQ(kept.size(), 10u);
  EXPECT_EQ(kept.front(), 0u);
  EXPECT_EQ(kept.back(), 39u);
  for (size_t i = 1; i < kept.size(); ++i) EXPECT_LE(kept[i] - kept[i - 1], 8u) << i;
}

TEST(MappingFrameSelection, ClosedRefusesAndDrains) {
  MappingFrameSelection selection(3);
  selection.Push(SquareAt(0, 0));
  selection.Close();
  EXPECT_FALSE(selection.Push(SquareAt(1, 10)));
  EXPECT_TRUE(selection.Pop(std::chrono::milliseconds(0)));
  EXPECT_FALSE(selection.Pop(std::chrono::milliseconds(10)));
}

}  // namespace
}  // namespace kerf::service
