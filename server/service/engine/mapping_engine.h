// The real mapping backend behind the service's MappingBackend seam: a tool's
// camera frames -> marker detection -> kerf::SegmentedMapBuilder; Finish()
// runs the global bundle adjustment, reconstructs the beam mesh and stores a
// new version (map + mesh + report) in the MapStore.
//
// Threads: AddFrame() runs on the tool's pipeline thread (under the tool's
// lock), so it only queues the frame (the image is shared, not copied) into
// the session's frame selection (mapping_frame_selection.h: bounded,
// kMappingQueueFrames; when the worker falls behind it leaves out the frames
// that add the least view, not the oldest). Each session has one worker
// thread that detects the markers and feeds the builder (local BAs
// included), below the tools' pipelines (thread_priority.h). Finish() closes
// the selection, waits until the worker has drained it, then runs the global
// BA, the reconstruction and the store write on the caller's thread (the
// service's mapping worker). Frames received, mapped and left out are
// counted, written into the version's note and replied.
//
// The new version becomes current only when it is at least as good as the
// beam's current one (mapstore/store/version_quality.h), unless the finish
// request says replace; the map's residual RMS (CheckMapResiduals) is
// recorded for that comparison.
//
// Reconstruction is injected (MeshReconstructor) so this library does not
// depend on the CGAL-backed kerf_reconstruct; without one, maps are stored
// without a mesh. A reconstruction that fails never loses the map: the
// version is stored without a mesh, the failure goes into its
// reconstruction report (report.json), the log and Finish()'s *mesh_error
// (which the service puts into the finish-mapping reply), and the record's
// mesh stays null. The record's map_version is the store's version number.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "mapstore/beam_map.h"
#include "server/core/camera.h"
#include "server/core/triangle_mesh.h"
#include "server/service/mapping_backend.h"
#include "server/service/thread_priority.h"

namespace kerf::service {

// Frames waiting for the mapping worker. Memory: a live camera's frames are
// its own (64 x 1280x720x3 = 177 MB at most); preloaded replays share theirs.
inline constexpr size_t kMappingQueueFrames = 64;

// Builds the mesh of a finished map. Returns an error when the beam could not
// be reconstructed; `report_json` (a JSON document) is filled either way when
// it can be, and stored with the version.
using MeshReconstructor =
    std::function<Status(const BeamMap& map, TriangleMesh* mesh, std::string* report_json)>;

// What a tool maps with: its calibration and the family and size of its tags.
struct MappingTool {
  Camera camera;
  std::string family = "stag-hd11";
  double tag_size = 0.020;  // metres
};

struct MappingEngineOptions {
  std::string store_root;         // the MapStore (created when missing)
  MeshReconstructor reconstruct;  // may be empty: maps are stored without a mesh
  size_t queue_frames = kMappingQueueFrames;
  // Hybrid ORB keypoints on the mapping images (keypoint_map.h), as in
  // `kerf map`: they carry tracking over stretches without tags and are
  // saved with the map. kerfd.yaml: `mapping_keypoints`.
  bool keypoints = true;
  // The sessions' workers run below the tools' pipelines (thread_priority.h).
  ThreadPriority worker_priority{5, true, 0};
  std::function<void(int level, const std::string& message)> log;  // may be empty
};

class MappingEngine : public MappingBackend {
 public:
  explicit MappingEngine(MappingEngineOptions options);

  // Registers a tool with an image source; Start() fails for other tools.
  void AddTool(const std::string& tool_id, const MappingTool& tool);
  size_t num_tools() const;

  Status Start(const std::string& tool_id, const std::string& beam_id, const BeamRecord* existing,
               std::unique_ptr<MappingSession>* session) override;

 private:
  MappingEngineOptions options_;
  mutable std::mutex mutex_;
  std::map<std::string, MappingTool> tools_;
};

}  // namespace kerf::service
