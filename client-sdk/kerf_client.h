/* The C ABI of Kerf's client SDK, for Unity/C#, Python ctypes and other FFI
 * users. A thin layer over kerf::Client (client-sdk/client.h): the same
 * semantics, plain C types, no exceptions crossing the boundary.
 *
 *   char err[256];
 *   kerf_client* c = kerf_client_create(-1, err, sizeof err);
 *   kerf_client_wait_for_server(c, 5.0);
 *   kerf_client_relocalize(c, "drill", "auto", 5.0, err, sizeof err);
 *   kerf_pose p;
 *   if (kerf_client_predict(c, "drill", kerf_now() + 0.016, &p) == 1) { ... }
 *   kerf_client_destroy(c);
 *
 * Strings are NUL-terminated UTF-8; ids longer than the fixed fields are
 * truncated.
 *
 * Threading: every function is thread-safe. Callbacks (kerf_client_on_pose,
 * kerf_client_on_mesh) run on a DDS receive thread: copy what you need and
 * return; never call a blocking function (requests, wait_for_server,
 * destroy) from a callback. Requests block the calling thread up to their
 * timeout. kerf_client_destroy waits for running callbacks to return; after
 * it no callback runs.
 *
 * Ownership: the caller owns every struct and buffer it passes in (the
 * library only fills them). Arrays the library allocates (kerf_client_mesh)
 * are freed with kerf_client_free. Pointers handed to callbacks are valid
 * only during the call. A kerf_client is owned by its creator and freed by
 * kerf_client_destroy. No exception crosses the boundary; failures are return
 * codes (0/1 for queries, reply codes for requests).
 *
 * Versioning: kerf_client_version() is the release, and the protocol version
 * says which kerfd versions this library talks to (docs/versioning.md). */
#ifndef KERF_CLIENT_SDK_KERF_CLIENT_H_
#define KERF_CLIENT_SDK_KERF_CLIENT_H_

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(__GNUC__)
#define KERF_CLIENT_API __attribute__((visibility("default")))
#else
#define KERF_CLIENT_API
#endif

typedef struct kerf_client kerf_client;

/* T_beam_camera of one tool sample: metres, quaternion x, y, z, w. */
typedef struct kerf_pose {
  char tool_id[64];
  char beam_id[64];
  uint32_t map_version;
  uint64_t frame_seq;
  double exposure_time; /* Unix s, mid-exposure */
  double publish_time;  /* Unix s, server */
  double receive_time;  /* Unix s, this client */
  double position[3];
  double orientation[4]; /* x, y, z, w */
  double covariance[36]; /* row-major (x y z rx ry rz) */
  uint32_t markers_used;
  float reprojection_rms_px;
  int32_t state; /* 0 idle, 1 ok, 2 lost, 3 relocalizing, 4 mapping */
} kerf_pose;

typedef struct kerf_beam_info {
  char beam_id[64];
  uint32_t map_version;
  uint32_t num_markers;
  uint32_t num_vertices;
  uint32_t num_triangles;
  double tag_size; /* metres */
  char family[32]; /* marker family, e.g. "stag-hd11" */
  double updated;  /* Unix s */
} kerf_beam_info;

/* Reply codes: 0 ok, 1 malformed, 2 unknown tool, 3 unknown beam, 4 busy,
 * 5 failed, 6 not available, -1 timeout, -2 no server, -3 bad argument. */
#define KERF_CLIENT_BAD_ARGUMENT (-3)

/* domain_id -1 = CYCLONEDDS_URI's default domain. NULL on failure, with the
 * reason in err (if not NULL). */
KERF_CLIENT_API kerf_client* kerf_client_create(int32_t domain_id, char* err, size_t err_len);
KERF_CLIENT_API void kerf_client_destroy(kerf_client* client);

/* 1 when a server is alive and matched, 0 after timeout_s. */
KERF_CLIENT_API int kerf_client_wait_for_server(kerf_client* client, double timeout_s);
KERF_CLIENT_API int kerf_client_server_alive(const kerf_client* client);

/* 1 and *out filled when the tool has a pose, 0 otherwise. */
KERF_CLIENT_API int kerf_client_latest_pose(const kerf_client* client, const char* tool_id,
                                            kerf_pose* out);
/* Constant-velocity prediction to unix_time (see kerf::Client::Predict). */
KERF_CLIENT_API int kerf_client_predict(const kerf_client* client, const char* tool_id,
                                        double unix_time, kerf_pose* out);

/* Called on a DDS thread for every pose of tool_id (NULL or "" = all tools).
 * Returns a subscription id (> 0) for kerf_client_remove_callback. */
typedef void (*kerf_pose_callback)(const kerf_pose* pose, void* user);
KERF_CLIENT_API int kerf_client_on_pose(kerf_client* client, const char* tool_id,
                                        kerf_pose_callback callback, void* user);
KERF_CLIENT_API void kerf_client_remove_callback(kerf_client* client, int id);

/* Requests: block up to timeout_s (< 0: the default) and return the reply
 * code; the server's message goes to message (if not NULL). */
KERF_CLIENT_API int kerf_client_relocalize(kerf_client* client, const char* tool_id,
                                           const char* beam_id, double timeout_s, char* message,
                                           size_t message_len);
KERF_CLIENT_API int kerf_client_start_mapping(kerf_client* client, const char* tool_id,
                                              const char* beam_id, double timeout_s, char* message,
                                              size_t message_len);
KERF_CLIENT_API int kerf_client_finish_mapping(kerf_client* client, const char* tool_id,
                                               double timeout_s, char* message, size_t message_len);
/* Fills up to `capacity` entries; *count receives the number of beams. */
KERF_CLIENT_API int kerf_client_list_beams(kerf_client* client, double timeout_s,
                                           kerf_beam_info* beams, size_t capacity, size_t* count);

/* The cached mesh of a beam: 1 and newly malloc'ed arrays (free with
 * kerf_client_free) when present, 0 otherwise. vertices: 3 floats each,
 * triangles: 3 indices each. */
KERF_CLIENT_API int kerf_client_mesh(const kerf_client* client, const char* beam_id,
                                     float** vertices, size_t* num_vertices, uint32_t** triangles,
                                     size_t* num_triangles, uint32_t* map_version);
KERF_CLIENT_API void kerf_client_free(void* p);

/* Unix seconds now (the clock poses are stamped with). */
KERF_CLIENT_API double kerf_now(void);

/* ---- Since 0.2 (client-sdk/kerf_client_c_more.cc) ---- */

/* The release ("0.2.0") and the DDS protocol version this library speaks. */
KERF_CLIENT_API const char* kerf_client_version(void);
KERF_CLIENT_API int kerf_client_protocol_version(void);

/* Asks the server for a beam's mesh and waits until it is in the cache
 * (then kerf_client_mesh returns it). Returns the reply code. */
KERF_CLIENT_API int kerf_client_get_mesh(kerf_client* client, const char* beam_id, double timeout_s,
                                         char* message, size_t message_len);
/* Any request kind of kerf.idl (REQUEST_*), for tools and tests. */
KERF_CLIENT_API int kerf_client_send_raw(kerf_client* client, int32_t kind, const char* tool_id,
                                         const char* beam_id, double timeout_s, char* message,
                                         size_t message_len);

/* Called on a DDS thread for every mesh that arrives; the arrays are valid
 * during the call only. Returns an id for kerf_client_remove_callback. */
typedef void (*kerf_mesh_callback)(const char* beam_id, uint32_t map_version, const float* vertices,
                                   size_t num_vertices, const uint32_t* triangles,
                                   size_t num_triangles, void* user);
KERF_CLIENT_API int kerf_client_on_mesh(kerf_client* client, kerf_mesh_callback callback,
                                        void* user);

/* Tools heard from so far: fills up to `capacity` ids of 64 chars each
 * (ids[i * 64]), returns how many there are. */
KERF_CLIENT_API size_t kerf_client_tools(const kerf_client* client, char* ids, size_t capacity);
/* Beams whose mesh is in the cache (kerf_client_mesh returns them), as
 * kerf_client_tools: up to `capacity` ids of 64 chars, returns how many. */
KERF_CLIENT_API size_t kerf_client_mesh_ids(const kerf_client* client, char* ids, size_t capacity);
/* Beams heard on kerf/beam_info (no request): fills up to `capacity`,
 * returns how many there are. */
KERF_CLIENT_API size_t kerf_client_beams(const kerf_client* client, kerf_beam_info* beams,
                                         size_t capacity);

/* The server's status (kerf/status). */
typedef struct kerf_tool_status {
  char tool_id[64];
  char camera[128];
  int32_t camera_state; /* 0 ok, 1 opening, 2 fault (retrying), 3 ended (reopening) */
  char camera_message[256];
  int32_t state; /* tracking state, as kerf_pose.state */
  char beam_id[64];
  uint32_t map_version;
  double fps;
  double latency_p50_ms; /* exposure -> publish, at the server */
  double latency_p99_ms;
  uint64_t frames_captured;
  uint64_t frames_published;
  uint64_t frames_dropped;
  uint32_t camera_reopens;
} kerf_tool_status;

typedef struct kerf_server_status {
  char server_id[64];
  char version[32];
  double stamp; /* Unix s */
  uint32_t num_beams;
  int32_t mapping_busy;
  uint32_t num_tools; /* tools the server has (may exceed the capacity given) */
} kerf_server_status;

/* 1 and *out (plus up to `capacity` tools) filled when a status has
 * arrived, 0 otherwise. */
KERF_CLIENT_API int kerf_client_status(const kerf_client* client, kerf_server_status* out,
                                       kerf_tool_status* tools, size_t capacity);

#ifdef __cplusplus
}
#endif

#endif /* KERF_CLIENT_SDK_KERF_CLIENT_H_ */
