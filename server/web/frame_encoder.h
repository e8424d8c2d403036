// The AR view's frames for one tool: the newest tracked image with the beam's
// contours drawn at the tracked pose, as JPEG, at most `fps` a second and only
// while a browser subscribes. Runs on its own thread at a lower priority than
// the tool pipelines: the tracking thread only hands over a reference to its
// image (no copy, no wait); frames arriving while one is being encoded
// replace each other (drop, don't queue).
#pragma once

#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "server/core/camera.h"
#include "server/core/triangle_mesh.h"
#include "server/service/latency_stats.h"
#include "server/service/tool_session.h"
#include "server/web/web_hub.h"

namespace kerf::web {

struct FrameEncoderOptions {
  double fps = 15.0;      // frames encoded per second at most
  int jpeg_quality = 80;  // 1..100
  int max_width = 1280;   // wider images are scaled down (aspect kept)
  int nice = 5;           // thread priority below the tool pipelines (0)
};

class FrameEncoder {
 public:
  // The mesh of a beam version (null when unknown or without a mesh).
  using MeshFn =
      std::function<std::shared_ptr<const TriangleMesh>(const std::string& beam, uint32_t version)>;

  FrameEncoder(std::string tool_id, Camera camera, FrameEncoderOptions options, WebHub* hub,
               MeshFn mesh);
  ~FrameEncoder();
  void Start();
  void Stop();

  // Any thread, never blocks for long: keeps the pose and its image.
  void Offer(const service::PoseOut& pose);

  struct Stats {
    uint64_t encoded = 0;
    uint64_t offered = 0;
    double fps = 0.0;            // encoded per second (recent window)
    double encode_ms_p50 = 0.0;  // overlay + JPEG, per frame
    double encode_ms_p99 = 0.0;
  };
  Stats stats() const;
  const std::string& tool_id() const { return tool_id_; }

 private:
  void Loop();
  std::string Encode(const service::PoseOut& pose);

  const std::string tool_id_;
  const Camera camera_;
  const FrameEncoderOptions options_;
  WebHub* hub_;
  MeshFn mesh_;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  bool have_new_ = false;
  service::PoseOut newest_;
  uint64_t encoded_ = 0;
  uint64_t offered_ = 0;
  service::LatencyStats encode_times_{120};
  std::thread thread_;

  // Encoder thread only: the contours of the beam version last drawn.
  struct Contours;
  std::shared_ptr<Contours> contours_;
};

}  // namespace kerf::web
