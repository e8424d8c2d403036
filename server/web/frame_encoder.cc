#include "server/web/frame_encoder.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "server/core/mesh_contours.h"
#include "server/web/web_messages.h"

namespace kerf::web {

struct FrameEncoder::Contours {
  std::string beam_id;
  uint32_t version = 0;
  std::shared_ptr<const TriangleMesh> mesh;
  MeshContours contours;
};

namespace {
double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}
}  // namespace

FrameEncoder::FrameEncoder(std::string tool_id, Camera camera, FrameEncoderOptions options,
                           WebHub* hub, MeshFn mesh)
    : tool_id_(std::move(tool_id)),
      camera_(std::move(camera)),
      options_(options),
      hub_(hub),
      mesh_(std::move(mesh)) {}

FrameEncoder::~FrameEncoder() { Stop(); }

void FrameEncoder::Start() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (thread_.joinable()) return;
  stop_ = false;
  thread_ = std::thread([this] { Loop(); });
}

void FrameEncoder::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void FrameEncoder::Offer(const service::PoseOut& pose) {
  if (!pose.image) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    newest_ = pose;  // the image is shared, not copied
    have_new_ = true;
    ++offered_;
  }
  wake_.notify_one();
}

FrameEncoder::Stats FrameEncoder::stats() const {
  Stats s;
  const service::LatencyStats::Summary t = encode_times_.Summarize();
  s.fps = t.fps;
  s.encode_ms_p50 = t.p50_s * 1e3;
  s.encode_ms_p99 = t.p99_s * 1e3;
  std::lock_guard<std::mutex> lock(mutex_);
  s.encoded = encoded_;
  s.offered = offered_;
  return s;
}

void FrameEncoder::Loop() {
  // Below the tool pipelines: a busy machine drops AR frames, not poses.
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), options_.nice);
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(1.0 / options_.fps));
  auto next_due = std::chrono::steady_clock::now();
  while (true) {
    service::PoseOut pose;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || have_new_; });
      if (stop_) return;
      if (hub_->FrameSubscribers(tool_id_) <= 0) {
        // Nobody looks: let the image go at once (do not hold camera buffers).
        have_new_ = false;
        newest_ = service::PoseOut{};
        continue;
      }
      if (std::chrono::steady_clock::now() < next_due) {
        // Too early: wait for the due time (a newer frame may replace this one).
        wake_.wait_until(lock, next_due, [&] { return stop_; });
        if (stop_) return;
      }
      pose = std::move(newest_);
      newest_ = service::PoseOut{};
      have_new_ = false;
    }
    next_due = std::max(next_due + period, std::chrono::steady_clock::now());
    if (!pose.image) continue;
    const auto t0 = std::chrono::steady_clock::now();
    std::string message = Encode(pose);
    const double took =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (message.empty()) continue;
    hub_->Set("frame:" + tool_id_,
              HubMessage{std::make_shared<const std::string>(std::move(message)), true});
    encode_times_.Add(NowSeconds(), took);
    std::lock_guard<std::mutex> lock(mutex_);
    ++encoded_;
  }
}

std::string FrameEncoder::Encode(const service::PoseOut& pose) {
  const auto image = std::static_pointer_cast<const cv::Mat>(pose.image);
  if (!image || image->empty()) return {};
  cv::Mat canvas;
  if (image->type() == CV_8UC1) {
    cv::cvtColor(*image, canvas, cv::COLOR_GRAY2BGR);
  } else if (image->type() == CV_8UC3) {
    canvas = image->clone();
  } else {
    return {};  // not an 8-bit camera image
  }
  if (pose.result.state == service::kTrackingOk && !pose.beam_id.empty() &&
      canvas.cols == camera_.width && canvas.rows == camera_.height) {
    if (!contours_ || contours_->beam_id != pose.beam_id ||
        contours_->version != pose.map_version) {
      auto c = std::make_shared<Contours>();
      c->beam_id = pose.beam_id;
      c->version = pose.map_version;
      c->mesh = mesh_ ? mesh_(pose.beam_id, pose.map_version) : nullptr;
      if (c->mesh) c->contours = ComputeMeshContours(*c->mesh);
      contours_ = std::move(c);
    }
    if (contours_->mesh) {
      ContourStyle style;
      style.thickness = std::max(2, canvas.cols / 400);
      DrawMeshContours(style, camera_, pose.result.T_beam_camera, contours_->contours, &canvas);
    }
  }
  if (canvas.cols > options_.max_width) {
    const double s = static_cast<double>(options_.max_width) / canvas.cols;
    cv::Mat small;
    cv::resize(canvas, small, cv::Size(), s, s, cv::INTER_AREA);
    canvas = small;
  }
  std::vector<unsigned char> jpeg;
  if (!cv::imencode(".jpg", canvas, jpeg, {cv::IMWRITE_JPEG_QUALITY, options_.jpeg_quality}))
    return {};
  FrameHeader h;
  h.tool_id = tool_id_;
  h.beam_id = pose.beam_id;
  h.map_version = pose.map_version;
  h.frame_seq = pose.frame_seq;
  h.exposure_time = pose.exposure_time;
  h.encoded_time = NowSeconds();
  h.state = pose.result.state;
  h.width = canvas.cols;
  h.height = canvas.rows;
  h.source_width = image->cols;
  h.source_height = image->rows;
  return FrameMessage(h, jpeg);
}

}  // namespace kerf::web
