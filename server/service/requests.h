// Requests and replies as plain C++ (the wire form is kerf::Request /
// kerf::Reply in idl/kerf.idl). Validation is a free function so every
// malformed request gets a reply that says what was wrong.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "server/core/status.h"
#include "server/service/beam_catalog.h"

namespace kerf::service {

// kerf REQUEST_* / REPLY_* values (idl/kerf.idl), mirrored without DDS.
enum class RequestKind : int32_t {
  kRelocalize = 1,
  kStartMapping = 2,
  kFinishMapping = 3,
  kListBeams = 4,
  kGetMesh = 5,
};
enum class ReplyCode : int32_t {
  kOk = 0,
  kMalformed = 1,
  kUnknownTool = 2,
  kUnknownBeam = 3,
  kBusy = 4,
  kFailed = 5,
  kNotAvailable = 6,
};
const char* ToString(RequestKind kind);
const char* ToString(ReplyCode code);

struct RequestMsg {
  std::string client_id;
  uint64_t request_id = 0;
  int32_t kind = 0;
  std::string tool_id;
  std::string beam_id;
  uint32_t flags = 0;  // kRequestFlag*
};

// Internal flags; on the wire, kind REQUEST_FINISH_MAPPING_REPLACE is a
// finish mapping with kRequestFlagReplaceCurrent (idl/kerf.idl).
inline constexpr uint32_t kRequestFlagReplaceCurrent = 1;

struct ReplyMsg {
  std::string client_id;
  uint64_t request_id = 0;
  int32_t kind = 0;
  ReplyCode code = ReplyCode::kOk;
  std::string message;
  std::string beam_id;
  uint32_t map_version = 0;
  // Finish mapping: why the stored version has no mesh ("" when it has one).
  std::string mesh_error;
  std::vector<BeamRecord> beams;  // list beams (sent as BeamInfo: sizes, not meshes)
  // Finish mapping: the current-version decision (FinishMappingResult).
  bool made_current = false;
  uint32_t current_version = 0;
  std::string current_reason;
  uint32_t tags = 0, previous_tags = 0;
  double residual_rms_px = -1.0, previous_residual_rms_px = -1.0;
  bool reconstructed = false, previous_reconstructed = false;
  double coverage = 0.0;
};

// The reply skeleton (ids and kind copied) for `request`.
ReplyMsg ReplyTo(const RequestMsg& request, ReplyCode code, std::string message);

// Checks the fields each kind needs: client id, known kind, tool id for
// relocalize/mapping, beam id for start mapping and get mesh; beam ids are
// at most 128 characters of [A-Za-z0-9_.-] ("auto" is only valid for
// relocalize). The message names the field.
Status ValidateRequest(const RequestMsg& request);

// True for ids Kerf accepts as beam or tool names (1-128 of [A-Za-z0-9_.-]).
bool IsValidId(const std::string& id);

}  // namespace kerf::service
