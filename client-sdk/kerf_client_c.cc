// The C ABI over kerf::Client. No exception crosses the boundary.
#include "client-sdk/kerf_client.h"

#include <cstdlib>
#include <cstring>
#include <exception>

#include "client-sdk/client.h"
#include "client-sdk/kerf_client_c_internal.h"

using kerf::client_c::Copy;

namespace {

void ToC(const kerf::client::ToolPose& p, kerf_pose* out) {
  std::memset(out, 0, sizeof(*out));
  Copy(p.tool_id, out->tool_id, sizeof(out->tool_id));
  Copy(p.beam_id, out->beam_id, sizeof(out->beam_id));
  out->map_version = p.map_version;
  out->frame_seq = p.frame_seq;
  out->exposure_time = p.exposure_time;
  out->publish_time = p.publish_time;
  out->receive_time = p.receive_time;
  for (int i = 0; i < 3; ++i) out->position[i] = p.position[i];
  for (int i = 0; i < 4; ++i) out->orientation[i] = p.orientation[i];
  for (int i = 0; i < 36; ++i) out->covariance[i] = p.covariance[i];
  out->markers_used = p.markers_used;
  out->reprojection_rms_px = p.reprojection_rms_px;
  out->state = static_cast<int32_t>(p.state);
}

int Finish(std::future<kerf::client::RequestResult> f, char* message, size_t len) {
  kerf::client::RequestResult r = f.get();
  Copy(r.message, message, len);
  return r.code;
}

}  // namespace

extern "C" {

kerf_client* kerf_client_create(int32_t domain_id, char* err, size_t err_len) {
  try {
    kerf::ClientOptions options;
    options.domain_id = domain_id;
    std::string error;
    auto c = kerf::Client::Create(options, &error);
    if (!c) {
      Copy(error, err, err_len);
      return nullptr;
    }
    return new kerf_client{std::move(c)};
  } catch (const std::exception& e) {
    Copy(e.what(), err, err_len);
    return nullptr;
  }
}

void kerf_client_destroy(kerf_client* client) { delete client; }

int kerf_client_wait_for_server(kerf_client* client, double timeout_s) {
  return client && client->client->WaitForServer(timeout_s) ? 1 : 0;
}

int kerf_client_server_alive(const kerf_client* client) {
  return client && client->client->ServerAlive() ? 1 : 0;
}

int kerf_client_latest_pose(const kerf_client* client, const char* tool_id, kerf_pose* out) {
  if (!client || !tool_id || !out) return 0;
  auto p = client->client->Latest(tool_id);
  if (!p) return 0;
  ToC(*p, out);
  return 1;
}

int kerf_client_predict(const kerf_client* client, const char* tool_id, double unix_time,
                        kerf_pose* out) {
  if (!client || !tool_id || !out) return 0;
  auto p = client->client->Predict(tool_id, unix_time);
  if (!p) return 0;
  ToC(*p, out);
  return 1;
}

int kerf_client_on_pose(kerf_client* client, const char* tool_id, kerf_pose_callback callback,
                        void* user) {
  if (!client || !callback) return 0;
  return client->client->OnPose(tool_id ? tool_id : "",
                                [callback, user](const kerf::client::ToolPose& p) {
                                  kerf_pose c;
                                  ToC(p, &c);
                                  callback(&c, user);
                                });
}

void kerf_client_remove_callback(kerf_client* client, int id) {
  if (client) client->client->RemoveCallback(id);
}

int kerf_client_relocalize(kerf_client* client, const char* tool_id, const char* beam_id,
                           double timeout_s, char* message, size_t message_len) {
  if (!client || !tool_id) return KERF_CLIENT_BAD_ARGUMENT;
  return Finish(client->client->Relocalize(tool_id, beam_id ? beam_id : "auto", timeout_s), message,
                message_len);
}

int kerf_client_start_mapping(kerf_client* client, const char* tool_id, const char* beam_id,
                              double timeout_s, char* message, size_t message_len) {
  if (!client || !tool_id || !beam_id) return KERF_CLIENT_BAD_ARGUMENT;
  return Finish(client->client->StartMapping(tool_id, beam_id, timeout_s), message, message_len);
}

int kerf_client_finish_mapping(kerf_client* client, const char* tool_id, double timeout_s,
                               char* message, size_t message_len) {
  if (!client || !tool_id) return KERF_CLIENT_BAD_ARGUMENT;
  return Finish(client->client->FinishMapping(tool_id, timeout_s), message, message_len);
}

int kerf_client_list_beams(kerf_client* client, double timeout_s, kerf_beam_info* beams,
                           size_t capacity, size_t* count) {
  if (!client) return KERF_CLIENT_BAD_ARGUMENT;
  kerf::client::RequestResult r = client->client->ListBeams(timeout_s).get();
  if (count) *count = r.beams.size();
  for (size_t i = 0; beams && i < r.beams.size() && i < capacity; ++i) {
    std::memset(&beams[i], 0, sizeof(beams[i]));
    Copy(r.beams[i].beam_id, beams[i].beam_id, sizeof(beams[i].beam_id));
    beams[i].map_version = r.beams[i].map_version;
    beams[i].num_markers = r.beams[i].num_markers;
    beams[i].num_vertices = r.beams[i].num_vertices;
    beams[i].num_triangles = r.beams[i].num_triangles;
    beams[i].tag_size = r.beams[i].tag_size;
    Copy(r.beams[i].family, beams[i].family, sizeof(beams[i].family));
    beams[i].updated = r.beams[i].updated;
  }
  return r.code;
}

int kerf_client_mesh(const kerf_client* client, const char* beam_id, float** vertices,
                     size_t* num_vertices, uint32_t** triangles, size_t* num_triangles,
                     uint32_t* map_version) {
  if (!client || !beam_id || !vertices || !triangles) return 0;
  auto m = client->client->Mesh(beam_id);
  if (!m) return 0;
  *vertices =
      static_cast<float*>(std::malloc(std::max<size_t>(1, m->vertices.size()) * sizeof(float)));
  *triangles = static_cast<uint32_t*>(
      std::malloc(std::max<size_t>(1, m->triangles.size()) * sizeof(uint32_t)));
  if (!*vertices || !*triangles) {
    std::free(*vertices);
    std::free(*triangles);
    *vertices = nullptr;
    *triangles = nullptr;
    return 0;
  }
  std::memcpy(*vertices, m->vertices.data(), m->vertices.size() * sizeof(float));
  std::memcpy(*triangles, m->triangles.data(), m->triangles.size() * sizeof(uint32_t));
  if (num_vertices) *num_vertices = m->vertices.size() / 3;
  if (num_triangles) *num_triangles = m->triangles.size() / 3;
  if (map_version) *map_version = m->map_version;
  return 1;
}

void kerf_client_free(void* p) { std::free(p); }

double kerf_now(void) { return kerf::client::NowUnixSeconds(); }

}  // extern "C"
