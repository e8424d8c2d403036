// The seams of a tool pipeline (capture -> detect -> track -> publish), as
// small interfaces so the DDS service runs with simple implementations (a
// pose replay) and takes the real camera + tracker when they are plugged in.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "server/core/geometry.h"
#include "server/core/status.h"

namespace kerf::service {

// One exposure of a tool's camera.
struct Frame {
  uint64_t seq = 0;            // per-source counter, continues across reopens
  double exposure_time = 0.0;  // Unix seconds, mid-exposure
  // Pose-only sources (replays, synthetic motion) deliver the pose itself;
  // image sources leave it empty and carry pixels through `payload`.
  std::optional<Rigid3d> T_beam_camera;
  std::vector<int> marker_ids;          // tags seen (for "auto" beam identification)
  std::shared_ptr<const void> payload;  // the image, for image trackers
};

enum class ReadResult {
  kFrame,  // *frame filled
  kEnd,    // the file or sequence ended: the pipeline reports it and reopens
  kFault,  // device error: reported and retried
  // One frame could not be decoded (an empty, corrupt or oversized image
  // file): counted, logged (*message names it) and skipped; the source
  // stays open and the next Read() delivers the frame after it.
  kBadFrame,
};

// Capture: paced by the source itself (a camera's frame rate, or a replay's
// timestamps). Read() blocks until the next frame, at most ~1 s.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual Status Open() = 0;
  virtual ReadResult Read(Frame* frame, std::string* message) = 0;
  virtual std::string uri() const = 0;
};

// What tracking produced for one frame.
struct TrackResult {
  int state = 0;  // kerf TRACKING_* values (see idl/kerf.idl)
  Rigid3d T_beam_camera = Rigid3d::Identity();
  std::array<double, 36> covariance{};  // row-major (x y z rx ry rz)
  int markers_used = 0;
  double reprojection_rms_px = 0.0;
};

// Detect + track against one beam. Called from the tool's pipeline thread only.
class FrameTracker {
 public:
  virtual ~FrameTracker() = default;
  // Selects the beam map to track against (beam already resolved from
  // "auto" by the session). Errors name the beam and what was wrong.
  virtual Status SetBeam(const std::string& beam_id, uint32_t map_version) = 0;
  virtual TrackResult Track(const Frame& frame) = 0;
  // Fills frame->marker_ids (the tags in view) when the source does not, for
  // "auto" beam identification; called on the pipeline thread before the
  // beam is resolved. Pose-only sources already carry their ids.
  virtual void DetectTags(Frame* /*frame*/) {}
};

// TRACKING_* constants mirrored here so this header needs no DDS include.
inline constexpr int kTrackingIdle = 0;
inline constexpr int kTrackingOk = 1;
inline constexpr int kTrackingLost = 2;
inline constexpr int kTrackingRelocalizing = 3;
inline constexpr int kTrackingMapping = 4;

}  // namespace kerf::service
