// kerfd's load report (server/service/load_report.h) and thread priorities
// (thread_priority.h): a tool that falls behind its configured rate is
// reported with the numbers and the likely cause; a tool that keeps up is not.
#include "server/service/load_report.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <thread>

#include "server/service/thread_priority.h"

namespace kerf::service {
namespace {

ToolSnapshot Tool(const std::string& id, double fps_target, double fps, double cpu_ms,
                  double wall_ms, uint64_t dropped) {
  ToolSnapshot t;
  t.tool_id = id;
  t.camera_state = kCameraOk;
  t.fps_target = fps_target;
  t.latency.fps = fps;
  t.latency.count = 300;
  t.process_wall.count = t.process_cpu.count = 300;
  t.process_cpu.mean_s = cpu_ms * 1e-3;
  t.process_wall.mean_s = wall_ms * 1e-3;
  t.frames_dropped = dropped;
  return t;
}

TEST(LoadReport, KeepingUpIsNotOverloaded) {
  const LoadReport r = AssessLoad(LoadReportOptions(), {Tool("drill", 30, 29.9, 12, 14, 3)},
                                  {Tool("drill", 30, 29.9, 12, 14, 3)});
  EXPECT_FALSE(r.overloaded) << r.message;
  EXPECT_TRUE(r.message.empty());
  EXPECT_NEAR(r.cpu_cores_needed, 0.012 * 30, 1e-9);
  EXPECT_GE(r.cpu_cores, 1);
}

TEST(LoadReport, BusyMachineIsSaidWithTheNumbers) {
  // CPU time well below wall time: the thread waited for a core.
  const LoadReport r = AssessLoad(LoadReportOptions(), {Tool("saw", 30, 25.9, 12, 41, 20)},
                                  {Tool("saw", 30, 26.0, 12, 40, 8)});
  ASSERT_TRUE(r.overloaded);
  ASSERT_EQ(r.tools.size(), 1u);
  EXPECT_TRUE(r.tools[0].overloaded);
  for (const char* part : {"25.9 of 30.0 fps", "12 frames dropped", "processing 41.0 ms > 33.3 ms",
                           "other work on this machine"}) {
    EXPECT_NE(r.message.find(part), std::string::npos) << part << " in: " << r.message;
  }
}

TEST(LoadReport, TooMuchConfiguredIsSaid) {
  std::vector<ToolSnapshot> tools;
  for (int i = 0; i < 2 * AvailableCpuCores() + 2; ++i) {
    tools.push_back(Tool(std::string("tool-") + std::to_string(i), 30, 22, 30, 31, 0));
  }
  const LoadReport r = AssessLoad(LoadReportOptions(), tools, {});
  ASSERT_TRUE(r.overloaded);
  EXPECT_GT(r.cpu_cores_needed, r.cpu_cores);
  EXPECT_NE(r.message.find("too much work is configured"), std::string::npos) << r.message;
}

TEST(LoadReport, MappingAndFaultedToolsAreNotJudged) {
  ToolSnapshot mapping = Tool("mapper", 15, 3, 1, 1, 100);
  mapping.mapping = true;
  ToolSnapshot faulted = Tool("cam", 30, 0, 0, 0, 0);
  faulted.camera_state = kCameraFault;
  const LoadReport r = AssessLoad(LoadReportOptions(), {mapping, faulted}, {});
  EXPECT_FALSE(r.overloaded) << r.message;
}

TEST(ThreadPriority, NiceIsPerThread) {
  const auto tid = [] { return static_cast<id_t>(syscall(SYS_gettid)); };
  const int before = getpriority(PRIO_PROCESS, tid());
  const int lower = std::min(before + 3, 19);  // lowering needs no privilege
  std::thread t([&] {
    ASSERT_TRUE(SetCurrentThreadPriority(ThreadPriority{lower, true, 0}).ok());
    EXPECT_EQ(getpriority(PRIO_PROCESS, tid()), lower);
  });
  t.join();
  EXPECT_EQ(getpriority(PRIO_PROCESS, tid()), before);  // the calling thread is untouched
  EXPECT_FALSE(SetCurrentThreadPriority(ThreadPriority{25, false, 0}).ok());
}

}  // namespace
}  // namespace kerf::service
