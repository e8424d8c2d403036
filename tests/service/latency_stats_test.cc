#include "server/service/latency_stats.h"

#include <gtest/gtest.h>

namespace kerf::service {
namespace {

TEST(LatencyStatsTest, FpsAndPercentilesOverTheWindow) {
  LatencyStats s(100);
  // 200 events at 30 Hz; only the last 100 count. Latencies 1..200 ms.
  for (int i = 0; i < 200; ++i) s.Add(i / 30.0, (i + 1) * 1e-3);
  const LatencyStats::Summary sum = s.Summarize();
  EXPECT_EQ(sum.count, 100u);
  EXPECT_NEAR(sum.fps, 30.0, 1e-9);
  // 101..200 ms, interpolated between ranks (sample_stats.h): 150.5, 199.01 ms.
  EXPECT_NEAR(sum.p50_s, 0.1505, 1e-12);
  EXPECT_NEAR(sum.p99_s, 0.19901, 1e-12);
  EXPECT_NEAR(sum.max_s, 0.200, 1e-12);
}

TEST(LatencyStatsTest, EmptyAndSingle) {
  LatencyStats s;
  EXPECT_EQ(s.Summarize().count, 0u);
  s.Add(1.0, 0.01);
  EXPECT_EQ(s.Summarize().fps, 0.0);
  EXPECT_EQ(s.Summarize().p50_s, 0.01);
}

}  // namespace
}  // namespace kerf::service
