#include "server/service/contained_pipeline.h"

#include <exception>
#include <utility>

namespace kerf::service {
namespace {

// "what()" of the exception in flight, for messages.
std::string CurrentExceptionText() {
  try {
    throw;
  } catch (const std::exception& e) {
    return e.what();
  } catch (...) {
    return "unknown exception";
  }
}

// Logs the 1st, 10th, 100th, ... exception of one kind: a frame that throws
// at 30 fps must not flood the journal.
class ExceptionLog {
 public:
  ExceptionLog(std::string tool_id, ContainedLogFn log)
      : tool_id_(std::move(tool_id)), log_(std::move(log)) {}
  void Report(const std::string& where, const std::string& what) {
    ++count_;
    if (count_ == next_report_ && log_) {
      log_(3, "tool " + tool_id_ + ": " + where + " threw (" + what + "; " +
                  std::to_string(count_) + " so far), contained");
      next_report_ *= 10;
    }
  }

 private:
  std::string tool_id_;
  ContainedLogFn log_;
  uint64_t count_ = 0;
  uint64_t next_report_ = 1;
};

class ContainedFrameSource : public FrameSource {
 public:
  ContainedFrameSource(std::unique_ptr<FrameSource> inner, std::string tool_id, ContainedLogFn log)
      : inner_(std::move(inner)), log_(std::move(tool_id), std::move(log)) {}

  Status Open() override {
    try {
      return inner_->Open();
    } catch (...) {
      const std::string what = CurrentExceptionText();
      log_.Report("opening " + inner_->uri(), what);
      return Status::Error(inner_->uri() + ": opening threw: " + what);
    }
  }

  ReadResult Read(Frame* frame, std::string* message) override {
    try {
      return inner_->Read(frame, message);
    } catch (...) {
      const std::string what = CurrentExceptionText();
      log_.Report("reading " + inner_->uri(), what);
      *message = inner_->uri() + ": reading a frame threw: " + what;
      return ReadResult::kFault;
    }
  }

  std::string uri() const override { return inner_->uri(); }

 private:
  std::unique_ptr<FrameSource> inner_;
  ExceptionLog log_;
};

class ContainedFrameTracker : public FrameTracker {
 public:
  ContainedFrameTracker(std::unique_ptr<FrameTracker> inner, std::string tool_id,
                        ContainedLogFn log)
      : inner_(std::move(inner)), log_(std::move(tool_id), std::move(log)) {}

  Status SetBeam(const std::string& beam_id, uint32_t map_version) override {
    try {
      return inner_->SetBeam(beam_id, map_version);
    } catch (...) {
      const std::string what = CurrentExceptionText();
      log_.Report("loading beam '" + beam_id + "'", what);
      return Status::Error("beam '" + beam_id + "': loading its map threw: " + what);
    }
  }

  TrackResult Track(const Frame& frame) override {
    try {
      return inner_->Track(frame);
    } catch (...) {
      log_.Report("tracking frame " + std::to_string(frame.seq), CurrentExceptionText());
      TrackResult lost;
      lost.state = kTrackingLost;
      return lost;
    }
  }

  void DetectTags(Frame* frame) override {
    try {
      inner_->DetectTags(frame);
    } catch (...) {
      log_.Report("detecting tags in frame " + std::to_string(frame->seq), CurrentExceptionText());
      frame->marker_ids.clear();
    }
  }

 private:
  std::unique_ptr<FrameTracker> inner_;
  ExceptionLog log_;
};

}  // namespace

std::unique_ptr<FrameSource> ContainFrameSource(std::unique_ptr<FrameSource> source,
                                                std::string tool_id, ContainedLogFn log) {
  return std::make_unique<ContainedFrameSource>(std::move(source), std::move(tool_id),
                                                std::move(log));
}

std::unique_ptr<FrameTracker> ContainFrameTracker(std::unique_ptr<FrameTracker> tracker,
                                                  std::string tool_id, ContainedLogFn log) {
  return std::make_unique<ContainedFrameTracker>(std::move(tracker), std::move(tool_id),
                                                 std::move(log));
}

}  // namespace kerf::service
