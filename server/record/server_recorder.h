// kerfd's own recording (`record:` in kerfd.yaml): every sample the service
// writes to DDS (through ServiceDds's sample tap, serialized right there:
// microseconds), plus the camera frames it tracked as
// sensor_msgs/CompressedImage with a CameraInfo per frame — frames are
// queued by reference (the pipeline's own image, not copied) and compressed
// on the recorder's thread, never on a tracking thread. The recording's
// health (written, dropped, write errors such as a full disk) is published
// on kerf/recording with every status sample; tracking never waits for it.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>

#include "server/core/camera.h"
#include "server/record/recorder.h"
#include "server/service/record_config.h"
#include "server/service/service_observer.h"

namespace kerf::record {

struct ServerRecorderOptions {
  service::RecordConfig config;
  std::string server_id = "kerfd";
  int32_t domain_id = -1;  // for kerf/recording (-1: CYCLONEDDS_URI's domain)
  // Image tools and their calibrations (camera_info); only these have frames.
  std::map<std::string, Camera> cameras;
};

class ServerRecorder : public service::ServiceObserver {
 public:
  // Creates the bag (config.path / session) and the kerf/recording writer.
  static Status Start(const ServerRecorderOptions& options, std::unique_ptr<ServerRecorder>* out);
  ~ServerRecorder() override;

  // For PoseService::SetSampleTap.
  service::ServiceDds::SampleTap Tap();
  void OnPose(const service::PoseOut& pose, double publish_time) override;
  void OnStatus(const service::ServerStatusOut& status) override;

  // Drains and closes the bag. After PoseService::Stop().
  Status Stop();
  const std::string& folder() const { return folder_; }
  RecorderStats Stats() const { return recorder_->Stats(); }

 private:
  struct Impl;
  ServerRecorder() = default;
  std::shared_ptr<const BagTopicInfo> TopicFor(const std::string& dds_topic, const char* type);

  ServerRecorderOptions options_;
  std::string folder_;
  std::unique_ptr<Recorder> recorder_;
  std::unique_ptr<Impl> impl_;
  std::set<std::string> image_tools_;
  std::mutex topics_mutex_;
  std::map<std::string, std::shared_ptr<const BagTopicInfo>> topics_;
};

// The ROS camera_info of a Kerf camera (plumb_bob / rational_polynomial /
// equidistant), as a CDR-serialized sensor_msgs/CameraInfo.
Status CameraInfoMessage(const Camera& camera, const std::string& frame_id, double stamp_unix,
                         std::vector<uint8_t>* cdr);

}  // namespace kerf::record
