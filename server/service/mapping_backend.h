// Mapping behind an interface: a tool's camera feeds frames while mapping;
// Finish() runs global bundle adjustment + reconstruction and returns the new
// beam record (the service stores it, publishes its mesh and replies). Finish
// runs on the service's mapping worker, never on a tracking thread.
#pragma once

#include <memory>
#include <string>

#include "server/service/beam_catalog.h"
#include "server/service/frame_source.h"

namespace kerf::service {

// What the finish-mapping request asks for.
struct FinishMappingOptions {
  // Make the new version current even when it is worse than the current
  // one (mapstore/store/version_quality.h); by default it becomes current
  // only when at least as good.
  bool replace_current = false;
};

// What Finish() did, for the reply.
struct FinishMappingResult {
  // The map was stored but its mesh could not be reconstructed: why ("" when
  // the new version has a mesh).
  std::string mesh_error;
  // Whether the new version became the beam's current one, which version is
  // current now, and why (one sentence with the numbers).
  bool made_current = true;
  uint32_t current_version = 0;
  std::string current_reason;
  // The measures the decision compared (new version, and the version that
  // was current before; previous_tags 0 for a new beam).
  uint32_t tags = 0;
  uint32_t previous_tags = 0;
  double coverage = 1.0;          // of the previous current's tag ids
  double residual_rms_px = -1.0;  // < 0: not measured
  double previous_residual_rms_px = -1.0;
  bool reconstructed = false;
  bool previous_reconstructed = false;
  // Frames the session received, fed to the mapper, and left out (the
  // coverage-aware selection under CPU shortage; docs/protocol.md).
  uint64_t frames_received = 0;
  uint64_t frames_mapped = 0;
  uint64_t frames_skipped = 0;
};

class MappingSession {
 public:
  virtual ~MappingSession() = default;
  // Called from the tool's pipeline thread for every frame while mapping:
  // must be quick (copy, queue, keyframe decision).
  virtual void AddFrame(const Frame& frame) = 0;
  // Blocking: global BA, reconstruction, storing. Fills *record; its
  // map_version is the store's version number when the backend stores the
  // map (0 lets the catalogue number it). A map stored without a mesh (the
  // reconstruction failed) is still a success: result->mesh_error says why
  // there is no mesh and goes into the reply. When the new version did not
  // become current (result->made_current false), the service keeps the
  // beam's current record.
  virtual Status Finish(const FinishMappingOptions& options, BeamRecord* record,
                        FinishMappingResult* result) = 0;
};

class MappingBackend {
 public:
  virtual ~MappingBackend() = default;
  // `existing` is the current record when the beam is already in the store.
  virtual Status Start(const std::string& tool_id, const std::string& beam_id,
                       const BeamRecord* existing, std::unique_ptr<MappingSession>* session) = 0;
};

}  // namespace kerf::service
