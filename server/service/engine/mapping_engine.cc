#include "server/service/engine/mapping_engine.h"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <opencv2/core.hpp>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

#include "idl/wire.h"

#include "mapstore/store/map_store.h"
#include "server/markers/marker_detector.h"
#include "server/service/engine/mapping_frame_selection.h"
#include "server/slam/map_quality.h"
#include "server/slam/mapping_detection.h"
#include "server/slam/segmented_map_builder.h"

namespace kerf::service {
namespace {

std::string JsonEscape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", static_cast<unsigned>(c));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out;
}

class EngineMappingSession : public MappingSession {
 public:
  EngineMappingSession(MappingEngineOptions engine, std::string tool_id, std::string beam_id,
                       const MappingTool& tool, const SegmentedMapBuilderOptions& options,
                       std::unique_ptr<MarkerDetector> detector)
      : engine_(std::move(engine)),
        tool_id_(std::move(tool_id)),
        beam_id_(std::move(beam_id)),
        tool_(tool),
        detector_(std::move(detector)),
        builder_(tool.camera, options),
        selection_(engine_.queue_frames) {
    worker_ = std::thread([this] { WorkLoop(); });
  }

  // Abandoned without Finish() (shutdown, tool removed): queued frames are
  // dropped, not processed.
  ~EngineMappingSession() override {
    abandon_ = true;
    StopWorker();
  }

  void AddFrame(const Frame& frame) override { selection_.Push(frame); }

  Status Finish(const FinishMappingOptions& finish, BeamRecord* record,
                FinishMappingResult* result) override {
    *result = FinishMappingResult();
    StopWorker();
    const uint64_t dropped = selection_.left_out();
    const uint64_t received = selection_.received();
    result->frames_received = received;
    result->frames_mapped = static_cast<uint64_t>(frames_);
    result->frames_skipped = dropped;
    const std::string what = "mapping beam '" + beam_id_ + "' with " + tool_id_;
    if (frames_ == 0) {
      if (wrong_size_ > 0) {
        return Status::Error(what + ": " + std::to_string(wrong_size_) + " frames were " +
                             wrong_size_text_ + " but the calibration is for " +
                             std::to_string(tool_.camera.width) + "x" +
                             std::to_string(tool_.camera.height));
      }
      return Status::Error(what + ": no image frames arrived");
    }
    BeamMap map;
    SegmentedMappingReport report;
    KERF_RETURN_IF_ERROR(builder_.Finish(&map, &report).WithContext(what));
    map.beam_id = beam_id_;
    map.family = tool_.family;
    map.tag_size = tool_.tag_size;
    if (map.markers.empty()) return Status::Error(what + ": no markers were mapped");

    AddVersionRequest add;
    std::optional<TriangleMesh> mesh;
    std::string reconstruction_failure;
    if (engine_.reconstruct) {
      TriangleMesh m;
      std::string report_json;
      const Status rs = engine_.reconstruct(map, &m, &report_json);
      if (rs.ok() && !m.triangles.empty()) {
        mesh = std::move(m);
      } else {
        reconstruction_failure = rs.ok() ? "the reconstruction produced no mesh" : rs.message();
      }
      add.report_json = report_json;
    } else {
      reconstruction_failure = "no mesh reconstruction in this server";
    }
    if (add.report_json.empty() && !reconstruction_failure.empty()) {
      add.report_json =
          "{\"ok\": false, \"error\": \"" + JsonEscape(reconstruction_failure) + "\"}";
    }
    const MapResidualCheck residuals = CheckMapResiduals(MapQualityOptions(), map);
    add.residual_rms_px = residuals.keyframes > 0 ? residuals.rms_px : -1.0;
    add.current = finish.replace_current ? CurrentPolicy::kReplace : CurrentPolicy::kIfNotWorse;
    add.map = map;
    add.mesh = mesh;
    add.tool = "kerfd";
    add.camera = tool_id_;
    add.note = "mapped by " + tool_id_ + ": " + std::to_string(received) + " frames received, " +
               std::to_string(frames_) + " mapped, " + std::to_string(dropped) + " left out; " +
               report.Summary();
    if (!reconstruction_failure.empty()) add.note += "; no mesh: " + reconstruction_failure;

    std::unique_ptr<MapStore> store;
    StoreOptions store_options;
    store_options.create = true;
    KERF_RETURN_IF_ERROR(MapStore::Open(engine_.store_root, store_options, &store)
                             .WithContext("map store " + engine_.store_root));
    AddVersionResult added;
    KERF_RETURN_IF_ERROR(store->AddVersion(beam_id_, add, &added)
                             .WithContext("storing the map of '" + beam_id_ + "'"));

    record->beam_id = beam_id_;
    record->map_version = static_cast<uint32_t>(added.version);  // the store's numbering
    result->mesh_error = reconstruction_failure;
    result->made_current = added.made_current;
    result->current_version = static_cast<uint32_t>(added.current_version);
    result->current_reason = added.current_reason;
    result->tags = static_cast<uint32_t>(added.quality.tags);
    result->previous_tags = static_cast<uint32_t>(added.previous_quality.tags);
    result->coverage = added.coverage;
    result->residual_rms_px = added.quality.residual_rms_px;
    result->previous_residual_rms_px = added.previous_quality.residual_rms_px;
    result->reconstructed = added.quality.reconstructed;
    result->previous_reconstructed = added.previous_quality.reconstructed;
    record->family = map.family;
    record->tag_size = map.tag_size;
    record->marker_ids.clear();
    for (const MapMarker& m : map.markers) record->marker_ids.insert(m.id);
    record->updated_unix = wire::NowUnixSeconds();
    record->mesh = mesh ? std::make_shared<const TriangleMesh>(std::move(*mesh)) : nullptr;

    std::string message = what + ": store version " + std::to_string(added.version) + ", " +
                          std::to_string(map.markers.size()) + " markers, " +
                          std::to_string(received) + " frames received, " +
                          std::to_string(frames_) + " mapped (" + std::to_string(dropped) +
                          " left out); " + added.current_reason;
    if (!added.conflicts.empty()) {
      message += ", " + std::to_string(added.conflicts.size()) + " tag ids shared with other beams";
    }
    if (reconstruction_failure.empty() && added.made_current) {
      Log(6, message);
    } else {
      Log(4, message + (reconstruction_failure.empty()
                            ? ""
                            : "; stored without a mesh: " + reconstruction_failure));
    }
    return Status::Ok();
  }

 private:
  void Log(int level, const std::string& message) const {
    if (engine_.log) engine_.log(level, message);
  }

  void StopWorker() {
    closing_ = true;
    selection_.Close();
    if (worker_.joinable()) worker_.join();
  }

  // Drains the queue until it is closed and empty.
  void WorkLoop() {
    // Below the tool pipelines: on a small machine a mapping session must
    // take the CPU the trackers leave, not delay their poses.
    const Status priority = SetCurrentThreadPriority(engine_.worker_priority);
    if (!priority.ok()) Log(4, "mapping worker of " + tool_id_ + ": " + priority.message());
    while (true) {
      std::optional<Frame> frame = selection_.Pop(std::chrono::milliseconds(100));
      if (abandon_) return;
      if (!frame) {
        if (closing_) return;  // closed and drained
        continue;
      }
      const auto image = std::static_pointer_cast<const cv::Mat>(frame->payload);
      if (!image || image->empty()) continue;
      if (image->cols != tool_.camera.width || image->rows != tool_.camera.height) {
        ++wrong_size_;
        wrong_size_text_ = std::to_string(image->cols) + "x" + std::to_string(image->rows);
        continue;
      }
      // Contained: a frame whose detection or keyframe step throws is
      // skipped and logged, never the end of kerfd (this is a worker thread).
      try {
        std::vector<MarkerObservation> observations;
        for (const MarkerDetection& d : detection_.Detect(*image)) {
          if (!d.family.empty() && d.family != tool_.family) continue;
          observations.push_back({d.id, d.corners});
        }
        if (engine_.keypoints) {
          builder_.AddFrame(static_cast<int64_t>(frame->seq), frame->exposure_time, observations,
                            *image);
        } else {
          builder_.AddFrame(static_cast<int64_t>(frame->seq), frame->exposure_time, observations);
        }
        ++frames_;
      } catch (const std::exception& e) {
        if (engine_.log) {
          engine_.log(3, "mapping " + beam_id_ + " with " + tool_id_ + ": frame " +
                             std::to_string(frame->seq) + " skipped: " + e.what());
        }
      }
    }
  }

  const MappingEngineOptions engine_;
  const std::string tool_id_;
  const std::string beam_id_;
  const MappingTool tool_;
  std::unique_ptr<MarkerDetector> detector_;  // worker thread only
  MappingDetection detection_{detector_.get(),
                              MappingDetectionOptions()};  // ROI between full searches
  SegmentedMapBuilder builder_;  // worker thread, then Finish() after the join
  // Leaves out the frames that add the least view when the worker falls behind.
  MappingFrameSelection selection_;
  std::atomic<bool> closing_{false};
  std::atomic<bool> abandon_{false};
  std::thread worker_;
  // Written by the worker, read by Finish() after the join.
  int64_t frames_ = 0;
  int64_t wrong_size_ = 0;
  std::string wrong_size_text_;
};

}  // namespace

MappingEngine::MappingEngine(MappingEngineOptions options) : options_(std::move(options)) {}

void MappingEngine::AddTool(const std::string& tool_id, const MappingTool& tool) {
  std::lock_guard<std::mutex> lock(mutex_);
  tools_[tool_id] = tool;
}

size_t MappingEngine::num_tools() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return tools_.size();
}

Status MappingEngine::Start(const std::string& tool_id, const std::string& beam_id,
                            const BeamRecord* existing, std::unique_ptr<MappingSession>* session) {
  MappingTool tool;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = tools_.find(tool_id);
    if (it == tools_.end()) {
      return Status::Error("tool '" + tool_id +
                           "' has no image source and calibration: it cannot map");
    }
    tool = it->second;
  }
  if (options_.store_root.empty()) return Status::Error("mapping needs a store (store: missing)");
  if (existing && !existing->family.empty() && existing->family != tool.family) {
    return Status::Error("beam '" + beam_id + "' has " + existing->family + " tags but tool '" +
                         tool_id + "' detects " + tool.family);
  }
  SegmentedMapBuilderOptions options;
  options.builder.beam_id = beam_id;
  options.builder.family = tool.family;
  options.builder.tag_size = tool.tag_size;
  options.builder.software_version = "kerfd";
  options.builder.keypoints.enabled = options_.keypoints;
  std::string error;
  if (!options.builder.Check(&error)) return Status::Error("mapping options: " + error);
  MarkerDetectorOptions detector_options;
  detector_options.family = tool.family;
  detector_options.camera = tool.camera;
  std::unique_ptr<MarkerDetector> detector;
  KERF_RETURN_IF_ERROR(CreateMarkerDetector(detector_options, &detector));
  *session = std::make_unique<EngineMappingSession>(options_, tool_id, beam_id, tool, options,
                                                    std::move(detector));
  return Status::Ok();
}

}  // namespace kerf::service
