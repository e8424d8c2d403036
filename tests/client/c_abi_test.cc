// The C ABI (kerf_client.h) against an in-process server on loopback DDS.
#include "client-sdk/kerf_client.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>

#include "tests/service/service_test_util.h"

namespace kerf {
namespace {

void CountPose(const kerf_pose* pose, void* user) {
  if (pose->state == 1) ++*static_cast<std::atomic<int>*>(user);
}

TEST(CAbiTest, PosesRequestsAndMeshes) {
  constexpr int kDomain = 81;
  service::PoseService server(testing::ServiceOptionsOn(kDomain),
                              testing::CatalogWith({{"beam-c", {5}}}, 3), nullptr, {});
  ASSERT_TRUE(server.AddTool(testing::OrbitTool("drill", 60.0)).ok());
  ASSERT_TRUE(server.Start().ok());

  char err[256] = "";
  kerf_client* c = kerf_client_create(kDomain, err, sizeof err);
  ASSERT_NE(c, nullptr) << err;
  ASSERT_EQ(kerf_client_wait_for_server(c, 10.0), 1);
  EXPECT_EQ(kerf_client_server_alive(c), 1);

  std::atomic<int> count{0};
  const int id = kerf_client_on_pose(c, "drill", CountPose, &count);
  EXPECT_GT(id, 0);

  char message[128] = "";
  EXPECT_EQ(kerf_client_relocalize(c, "drill", "beam-c", 5.0, message, sizeof message), 0)
      << message;
  EXPECT_EQ(kerf_client_relocalize(c, "drill", "nope", 5.0, message, sizeof message), 3);
  EXPECT_NE(std::string(message).find("nope"), std::string::npos);
  EXPECT_EQ(kerf_client_relocalize(c, nullptr, "beam-c", 5.0, message, sizeof message),
            KERF_CLIENT_BAD_ARGUMENT);
  EXPECT_EQ(kerf_client_start_mapping(c, "drill", "x", 5.0, message, sizeof message), 6);

  ASSERT_TRUE(testing::WaitUntil([&] { return count >= 10; }, 5.0));
  kerf_pose p;
  ASSERT_EQ(kerf_client_latest_pose(c, "drill", &p), 1);
  EXPECT_STREQ(p.tool_id, "drill");
  EXPECT_STREQ(p.beam_id, "beam-c");
  EXPECT_EQ(p.state, 1);
  const Rigid3d T = service::OrbitSource::PoseAt(0.5, p.frame_seq / 60.0);
  EXPECT_NEAR(p.position[0], T.translation().x(), 1e-12);
  kerf_pose predicted;
  ASSERT_EQ(kerf_client_predict(c, "drill", p.exposure_time + 0.01, &predicted), 1);
  EXPECT_DOUBLE_EQ(predicted.exposure_time, p.exposure_time + 0.01);
  EXPECT_EQ(kerf_client_latest_pose(c, "saw", &p), 0);
  kerf_client_remove_callback(c, id);

  kerf_beam_info beams[4];
  size_t n = 0;
  EXPECT_EQ(kerf_client_list_beams(c, 5.0, beams, 4, &n), 0);
  ASSERT_EQ(n, 1u);
  EXPECT_STREQ(beams[0].beam_id, "beam-c");
  EXPECT_EQ(beams[0].num_triangles, 18u);

  float* vertices = nullptr;
  uint32_t* triangles = nullptr;
  size_t nv = 0, nt = 0;
  uint32_t version = 0;
  ASSERT_TRUE(testing::WaitUntil(
      [&] { return kerf_client_mesh(c, "beam-c", &vertices, &nv, &triangles, &nt, &version) == 1; },
      5.0));
  EXPECT_EQ(nv, 16u);
  EXPECT_EQ(nt, 18u);
  EXPECT_EQ(version, 1u);
  EXPECT_FLOAT_EQ(vertices[3 * 15 + 0], 1.2f);  // far corner of the 3x3 grid
  char mesh_ids[4 * 64] = {};
  ASSERT_EQ(kerf_client_mesh_ids(c, mesh_ids, 4), 1u);
  EXPECT_STREQ(mesh_ids, "beam-c");
  EXPECT_EQ(kerf_client_mesh_ids(c, nullptr, 0), 1u);  // how many, without a buffer
  kerf_client_free(vertices);
  kerf_client_free(triangles);
  EXPECT_GT(kerf_now(), 1.6e9);
  kerf_client_destroy(c);
  server.Stop();
}

TEST(CAbiTest, NullClientIsHarmless) {
  kerf_pose p;
  EXPECT_EQ(kerf_client_latest_pose(nullptr, "x", &p), 0);
  EXPECT_EQ(kerf_client_server_alive(nullptr), 0);
  EXPECT_EQ(kerf_client_list_beams(nullptr, 1.0, nullptr, 0, nullptr), KERF_CLIENT_BAD_ARGUMENT);
  EXPECT_EQ(kerf_client_mesh_ids(nullptr, nullptr, 0), 0u);
  EXPECT_EQ(kerf_client_tools(nullptr, nullptr, 0), 0u);
  kerf_client_destroy(nullptr);
}

}  // namespace
}  // namespace kerf
