// The C ABI's status, mesh, tool-list and version functions (kerf_client.h,
// "Since 0.2"). No exception crosses the boundary.
#include <cstring>
#include <exception>

#include "client-sdk/kerf_client.h"
#include "client-sdk/kerf_client_c_internal.h"
#include "kerf_version.h"

using kerf::client_c::Copy;

namespace {

int Finish(std::future<kerf::client::RequestResult> f, char* message, size_t len) {
  try {
    kerf::client::RequestResult r = f.get();
    Copy(r.message, message, len);
    return r.code;
  } catch (const std::exception& e) {
    Copy(e.what(), message, len);
    return kerf::client::RequestResult::kTimeout;
  }
}

void ToC(const kerf::client::ToolStatus& t, kerf_tool_status* out) {
  std::memset(out, 0, sizeof(*out));
  Copy(t.tool_id, out->tool_id, sizeof(out->tool_id));
  Copy(t.camera, out->camera, sizeof(out->camera));
  out->camera_state = t.camera_state;
  Copy(t.camera_message, out->camera_message, sizeof(out->camera_message));
  out->state = static_cast<int32_t>(t.state);
  Copy(t.beam_id, out->beam_id, sizeof(out->beam_id));
  out->map_version = t.map_version;
  out->fps = t.fps;
  out->latency_p50_ms = t.latency_p50_ms;
  out->latency_p99_ms = t.latency_p99_ms;
  out->frames_captured = t.frames_captured;
  out->frames_published = t.frames_published;
  out->frames_dropped = t.frames_dropped;
  out->camera_reopens = t.camera_reopens;
}

}  // namespace

extern "C" {

const char* kerf_client_version(void) { return KERF_RELEASE_VERSION; }
int kerf_client_protocol_version(void) { return KERF_PROTOCOL_VERSION; }

int kerf_client_get_mesh(kerf_client* client, const char* beam_id, double timeout_s, char* message,
                         size_t message_len) {
  if (!client || !beam_id) return KERF_CLIENT_BAD_ARGUMENT;
  return Finish(client->client->GetMesh(beam_id, timeout_s), message, message_len);
}

int kerf_client_send_raw(kerf_client* client, int32_t kind, const char* tool_id,
                         const char* beam_id, double timeout_s, char* message, size_t message_len) {
  if (!client) return KERF_CLIENT_BAD_ARGUMENT;
  return Finish(
      client->client->SendRaw(kind, tool_id ? tool_id : "", beam_id ? beam_id : "", timeout_s),
      message, message_len);
}

int kerf_client_on_mesh(kerf_client* client, kerf_mesh_callback callback, void* user) {
  if (!client || !callback) return 0;
  return client->client->OnMesh([callback, user](const kerf::client::BeamMesh& m) {
    callback(m.beam_id.c_str(), m.map_version, m.vertices.data(), m.vertices.size() / 3,
             m.triangles.data(), m.triangles.size() / 3, user);
  });
}

size_t kerf_client_tools(const kerf_client* client, char* ids, size_t capacity) {
  if (!client) return 0;
  const std::vector<std::string> tools = client->client->Tools();
  for (size_t i = 0; ids && i < tools.size() && i < capacity; ++i) Copy(tools[i], ids + i * 64, 64);
  return tools.size();
}

size_t kerf_client_mesh_ids(const kerf_client* client, char* ids, size_t capacity) {
  if (!client) return 0;
  const std::vector<std::string> beams = client->client->MeshIds();
  for (size_t i = 0; ids && i < beams.size() && i < capacity; ++i) Copy(beams[i], ids + i * 64, 64);
  return beams.size();
}

size_t kerf_client_beams(const kerf_client* client, kerf_beam_info* beams, size_t capacity) {
  if (!client) return 0;
  const std::vector<kerf::client::BeamInfo> infos = client->client->Beams();
  for (size_t i = 0; beams && i < infos.size() && i < capacity; ++i) {
    std::memset(&beams[i], 0, sizeof(beams[i]));
    Copy(infos[i].beam_id, beams[i].beam_id, sizeof(beams[i].beam_id));
    beams[i].map_version = infos[i].map_version;
    beams[i].num_markers = infos[i].num_markers;
    beams[i].num_vertices = infos[i].num_vertices;
    beams[i].num_triangles = infos[i].num_triangles;
    beams[i].tag_size = infos[i].tag_size;
    Copy(infos[i].family, beams[i].family, sizeof(beams[i].family));
    beams[i].updated = infos[i].updated;
  }
  return infos.size();
}

int kerf_client_status(const kerf_client* client, kerf_server_status* out, kerf_tool_status* tools,
                       size_t capacity) {
  if (!client || !out) return 0;
  const auto status = client->client->Status();
  if (!status) return 0;
  std::memset(out, 0, sizeof(*out));
  Copy(status->server_id, out->server_id, sizeof(out->server_id));
  Copy(status->version, out->version, sizeof(out->version));
  out->stamp = status->stamp;
  out->num_beams = status->num_beams;
  out->mapping_busy = status->mapping_busy ? 1 : 0;
  out->num_tools = static_cast<uint32_t>(status->tools.size());
  for (size_t i = 0; tools && i < status->tools.size() && i < capacity; ++i) {
    ToC(status->tools[i], &tools[i]);
  }
  return 1;
}

}  // extern "C"
