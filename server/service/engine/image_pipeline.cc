#include "server/service/engine/image_pipeline.h"

#include <chrono>
#include <opencv2/core.hpp>
#include <thread>

#include "idl/wire.h"

#include "mapstore/store/map_store.h"
#include "server/core/image_source.h"
#include "server/markers/marker_detector.h"
#include "server/tracking/tracker.h"

namespace kerf::service {
namespace {

class ImageFrameSource : public FrameSource {
 public:
  ImageFrameSource(std::string uri, double fps, bool preload)
      : uri_(std::move(uri)),
        fps_(fps),
        preload_(preload),
        live_(uri_.rfind("v4l2:", 0) == 0 || IsStreamUrl(uri_)),
        recorded_(uri_.rfind("bag:", 0) == 0) {}

  Status Open() override {
    source_.reset();
    ImageSourceOptions options;
    if (fps_ > 0) options.fps = fps_;
    if (!preload_) {
      start_ = std::chrono::steady_clock::now();
      index_ = 0;
      return OpenImageSource(uri_, options, &source_);
    }
    // Decoded once, at the first open; a reopen at the end replays memory,
    // and the pacing goes on across the loop (one frame period between the
    // last frame and the first, as from a camera).
    if (preloaded_) {
      source_ = MakeMemoryImageSource(preloaded_, description_);
      return Status::Ok();
    }
    if (live_) return Status::Error(uri_ + ": preload is for folders and videos, not cameras");
    std::unique_ptr<ImageSource> files;
    KERF_RETURN_IF_ERROR(OpenImageSource(uri_, options, &files));
    auto frames = std::make_shared<std::vector<kerf::Frame>>();
    // Bad frames are skipped at preload; Read() reports each once.
    KERF_RETURN_IF_ERROR(ReadAllFrames(files.get(), frames.get(), 100000, [this](const Status& s) {
                           preload_bad_frames_.push_back(s.message());
                         }).WithContext(uri_ + ": preload"));
    if (frames->empty()) return Status::Error(uri_ + ": preload: no frames");
    preloaded_ = std::move(frames);
    description_ = files->Description() + " (preloaded)";
    source_ = MakeMemoryImageSource(preloaded_, description_);
    start_ = std::chrono::steady_clock::now();  // pacing starts after decoding
    index_ = 0;
    return Status::Ok();
  }

  ReadResult Read(Frame* frame, std::string* message) override {
    if (!source_) {
      *message = uri_ + ": not open";
      return ReadResult::kFault;
    }
    if (!preload_bad_frames_.empty()) {
      *message = preload_bad_frames_.back();
      preload_bad_frames_.pop_back();
      return ReadResult::kBadFrame;
    }
    kerf::Frame image;
    bool end = false;
    Status s = source_->Next(&image, &end);
    if (!s.ok()) {
      *message = s.message();
      if (!source_->SkippedBadFrame()) return ReadResult::kFault;
      ++index_;  // its time slot passes: the frames after it keep their pace
      return ReadResult::kBadFrame;
    }
    if (end) {
      *message = uri_ + ": end of stream";
      return ReadResult::kEnd;
    }
    frame->seq = seq_++;
    frame->exposure_time = image.timestamp;
    if (!live_ && fps_ > 0) {
      // A file or folder stands in for a live camera: paced at fps and
      // stamped with the wall clock (its own stamps start at 0). A
      // recording (bag:) keeps the exposure times it was tracked at, so a
      // re-run compares frame by frame with what was published live.
      std::this_thread::sleep_until(start_ +
                                    std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(index_ / fps_)));
      if (!recorded_) frame->exposure_time = wire::NowUnixSeconds();
    }
    ++index_;
    frame->T_beam_camera.reset();
    frame->marker_ids.clear();
    frame->payload = std::make_shared<cv::Mat>(std::move(image.image));
    return ReadResult::kFrame;
  }

  std::string uri() const override { return uri_; }

 private:
  std::string uri_;
  double fps_;
  bool preload_;
  bool live_;
  bool recorded_;  // bag:SESSION:TOOL (server/record/bag_image_source.h)
  std::shared_ptr<const std::vector<kerf::Frame>> preloaded_;
  std::string description_;                      // a camera: its own pacing and mid-exposure stamps
  std::vector<std::string> preload_bad_frames_;  // skipped at preload, not yet reported
  std::unique_ptr<ImageSource> source_;
  uint64_t seq_ = 0;
  int64_t index_ = 0;
  std::chrono::steady_clock::time_point start_;
};

class ImageTracker : public FrameTracker {
 public:
  ImageTracker(std::shared_ptr<MapStore> store, Camera camera, std::string family,
               std::unique_ptr<MarkerDetector> detector)
      : store_(std::move(store)),
        camera_(std::move(camera)),
        family_(std::move(family)),
        detector_(std::move(detector)) {}

  Status SetBeam(const std::string& beam_id, uint32_t map_version) override {
    // The catalogue carries the store's version numbers: track exactly the
    // version the poses will name (0: the store's current one).
    auto map = std::make_shared<BeamMap>();
    KERF_RETURN_IF_ERROR(store_->LoadMap(beam_id, static_cast<int>(map_version), map.get())
                             .WithContext("loading the map of beam '" + beam_id + "' version " +
                                          std::to_string(map_version)));
    MarkerDetectorOptions options;
    options.family = family_;
    options.camera = camera_;
    std::unique_ptr<MarkerDetector> detector;
    KERF_RETURN_IF_ERROR(CreateMarkerDetector(options, &detector));
    tracker_ =
        std::make_unique<Tracker>(std::move(map), camera_, TrackerOptions{}, std::move(detector));
    return Status::Ok();
  }

  TrackResult Track(const Frame& frame) override {
    TrackResult r;
    const auto image = std::static_pointer_cast<const cv::Mat>(frame.payload);
    if (!tracker_) {
      r.state = kTrackingIdle;
      return r;
    }
    if (!image || image->empty()) {
      r.state = kTrackingLost;
      return r;
    }
    const TrackingResult t = tracker_->ProcessImage(*image, frame.exposure_time);
    r.state = t.has_pose() ? kTrackingOk : kTrackingLost;
    r.T_beam_camera = t.T_beam_camera;
    for (int i = 0; i < 6; ++i) {
      for (int j = 0; j < 6; ++j) r.covariance[i * 6 + j] = t.covariance(i, j);
    }
    r.markers_used = t.markers_used();
    r.reprojection_rms_px = t.rms_px;
    return r;
  }

  void DetectTags(Frame* frame) override {
    const auto image = std::static_pointer_cast<const cv::Mat>(frame->payload);
    if (!detector_ || !image || image->empty()) return;
    frame->marker_ids.clear();
    for (const MarkerDetection& d : detector_->Detect(*image)) frame->marker_ids.push_back(d.id);
  }

 private:
  std::shared_ptr<MapStore> store_;
  Camera camera_;
  std::string family_;
  std::unique_ptr<MarkerDetector> detector_;  // for DetectTags()
  std::unique_ptr<Tracker> tracker_;
};

}  // namespace

Status LoadMapStore(const std::string& root, BeamCatalog* catalog) {
  std::unique_ptr<MapStore> store;
  StoreOptions options;
  options.create = false;
  KERF_RETURN_IF_ERROR(MapStore::Open(root, options, &store).WithContext("map store " + root));
  std::vector<BeamInfo> beams;
  KERF_RETURN_IF_ERROR(store->ListBeams(&beams));
  for (const BeamInfo& b : beams) {
    BeamRecord r;
    r.beam_id = b.beam_id;
    r.family = b.family;
    r.tag_size = b.tag_size;
    r.updated_unix = static_cast<double>(b.updated_unix);
    std::vector<int> ids;
    KERF_RETURN_IF_ERROR(store->TagIds(b.beam_id, 0, &ids));
    r.marker_ids.insert(ids.begin(), ids.end());
    if (b.has_mesh) {
      auto mesh = std::make_shared<TriangleMesh>();
      KERF_RETURN_IF_ERROR(store->LoadMesh(b.beam_id, 0, mesh.get()));
      r.mesh = std::move(mesh);
    }
    // One numbering: the catalogue (and so DDS and the replies) carries the
    // store's version number of the current version.
    r.map_version = static_cast<uint32_t>(b.current_version);
    KERF_RETURN_IF_ERROR(catalog->Put(std::move(r), nullptr));
  }
  return Status::Ok();
}

std::unique_ptr<FrameSource> MakeImageFrameSource(const std::string& uri, double fps,
                                                  bool preload) {
  return std::make_unique<ImageFrameSource>(uri, fps, preload);
}

Status MakeImageTracker(const std::string& store_root, const Camera& camera,
                        const std::string& family, std::unique_ptr<FrameTracker>* tracker) {
  std::unique_ptr<MapStore> store;
  StoreOptions options;
  options.create = false;
  KERF_RETURN_IF_ERROR(
      MapStore::Open(store_root, options, &store).WithContext("map store " + store_root));
  MarkerDetectorOptions detector_options;
  detector_options.family = family;
  detector_options.camera = camera;
  std::unique_ptr<MarkerDetector> detector;
  KERF_RETURN_IF_ERROR(CreateMarkerDetector(detector_options, &detector));
  *tracker = std::make_unique<ImageTracker>(std::shared_ptr<MapStore>(std::move(store)), camera,
                                            family, std::move(detector));
  return Status::Ok();
}

}  // namespace kerf::service
