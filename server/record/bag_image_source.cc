#include "server/record/bag_image_source.h"

#include <mutex>
#include <opencv2/imgcodecs.hpp>

#include "idl/wire.h"
#include "ros2/sensor_msgs.h"
#include "server/core/image_source.h"
#include "server/record/bag_reader.h"
#include "server/record/bag_topics.h"
#include "server/record/cdr.h"

namespace kerf::record {
namespace {

class BagImageSource : public ImageSource {
 public:
  BagImageSource(std::unique_ptr<BagReader> reader, std::string uri, int topic, bool grayscale)
      : reader_(std::move(reader)), uri_(std::move(uri)), topic_(topic), grayscale_(grayscale) {
    reader_->SetFilter({topic});
  }

  Status Next(Frame* frame, bool* end_of_stream) override {
    BagMessage m;
    KERF_RETURN_IF_ERROR(reader_->Next(&m, end_of_stream).WithContext(uri_));
    if (*end_of_stream) return Status::Ok();
    CdrSample sample(&sensor_msgs_msg_dds__CompressedImage__desc);
    KERF_RETURN_IF_ERROR(
        sample.Decode(m.data).WithContext(uri_ + ": frame " + std::to_string(index_)));
    const auto* img = sample.as<sensor_msgs_msg_dds__CompressedImage_>();
    const cv::Mat bytes(1, static_cast<int>(img->data._length), CV_8UC1, img->data._buffer);
    cv::Mat image;
    try {
      image = cv::imdecode(bytes, grayscale_ ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
    } catch (const cv::Exception&) {
      image.release();
    }
    if (image.empty())
      return Status::Error(uri_ + ": frame " + std::to_string(index_) + ": cannot decode its " +
                           (img->format ? img->format : "?") + " image");
    frame->index = index_++;
    frame->timestamp = wire::ToSeconds(img->header.stamp.sec, img->header.stamp.nanosec);
    frame->image = image;
    frame->name.clear();
    return Status::Ok();
  }

  std::string Description() const override {
    return uri_ + " (" + std::to_string(FrameCount()) + " recorded frames)";
  }
  int64_t FrameCount() const override {
    return static_cast<int64_t>(reader_->topics()[topic_].message_count);
  }

 private:
  std::unique_ptr<BagReader> reader_;
  std::string uri_;
  int topic_;
  bool grayscale_;
  int64_t index_ = 0;
};

Status OpenBagSource(const std::string& rest, const ImageSourceOptions& options,
                     std::unique_ptr<ImageSource>* source) {
  const std::string uri = "bag:" + rest;
  const size_t colon = rest.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == rest.size())
    return Status::Error(uri + ": expected bag:SESSION:TOOL");
  const std::string session = rest.substr(0, colon), tool = rest.substr(colon + 1);
  std::unique_ptr<BagReader> reader;
  KERF_RETURN_IF_ERROR(BagReader::Open(session, &reader).WithContext(uri));
  const std::string topic = BagTopicName(ImageTopic(tool));
  const int index = reader->FindTopic(topic);
  if (index < 0 || reader->topics()[index].info.type != kCompressedImageType) {
    std::string tools;
    for (const BagTopicSummary& t : reader->topics())
      if (t.info.type == kCompressedImageType) tools += (tools.empty() ? "" : ", ") + t.info.name;
    return Status::Error(uri + ": the bag has no " + topic +
                         " (image topics: " + (tools.empty() ? "none" : tools) + ")");
  }
  std::unique_ptr<BagImageSource> s(
      new BagImageSource(std::move(reader), uri, index, options.grayscale));
  if (options.preload) {
    auto frames = std::make_shared<std::vector<Frame>>();
    KERF_RETURN_IF_ERROR(ReadAllFrames(s.get(), frames.get()));
    *source = MakeMemoryImageSource(frames, s->Description() + ", preloaded");
    return Status::Ok();
  }
  *source = std::move(s);
  return Status::Ok();
}

}  // namespace

Status RegisterBagImageSource() {
  static std::once_flag once;
  static Status result;
  std::call_once(once, [] {
    if (!IsImageSourceSchemeRegistered("bag"))
      result = RegisterImageSourceScheme("bag", OpenBagSource);
  });
  return result;
}

}  // namespace kerf::record
