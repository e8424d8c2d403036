#include "server/record/bag_player.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <set>
#include <thread>

#include "idl/wire.h"
#include "server/record/bag_reader.h"
#include "server/record/bag_topics.h"
#include "server/record/cdr.h"

namespace kerf::record {
namespace {

using Clock = std::chrono::steady_clock;

struct TopicWriter {
  dds_entity_t writer = 0;
  const dds_topic_descriptor_t* type = nullptr;
};

}  // namespace

Status BagPlayerOptions::Check() const {
  if (!(rate > 0)) return Status::Error("--rate must be > 0");
  if (wait_for_subscriber_s < 0) return Status::Error("wait_for_subscriber_s must be >= 0");
  return Status::Ok();
}

Status PlayBag(const std::string& bag, const BagPlayerOptions& options,
               const std::atomic<bool>* stop, BagPlayStats* stats,
               const std::function<void(const std::string&)>& log) {
  KERF_RETURN_IF_ERROR(options.Check());
  std::unique_ptr<BagReader> reader;
  KERF_RETURN_IF_ERROR(BagReader::Open(bag, &reader));
  const dds_domainid_t domain =
      options.domain_id < 0 ? DDS_DOMAIN_DEFAULT : static_cast<dds_domainid_t>(options.domain_id);
  const dds_entity_t p = dds_create_participant(domain, nullptr, nullptr);
  if (p < 0) return Status::Error(wire::DdsError("dds_create_participant", p));
  wire::Entity participant(p);

  std::vector<TopicWriter> writers(reader->topics().size());
  std::set<int> played;
  for (size_t i = 0; i < reader->topics().size(); ++i) {
    const BagTopicInfo& t = reader->topics()[i].info;
    if (!options.topics.empty() &&
        std::find(options.topics.begin(), options.topics.end(), t.name) == options.topics.end())
      continue;
    const dds_topic_descriptor_t* type = DescriptorOf(t.type);
    if (!type || t.serialization_format != "cdr") {
      stats->warnings.push_back(t.name + ": type " + t.type + " (" + t.serialization_format +
                                ") is not one Kerf publishes: not replayed");
      if (log) log(stats->warnings.back());
      continue;
    }
    const std::string dds_name = DdsTopicName(t.name, t.type);
    std::string error;
    const dds_entity_t w =
        wire::CreateWriter(p, type, dds_name.c_str(), ReplayWriterQos(dds_name), &error);
    if (w <= 0) return Status::Error(error);
    writers[i] = TopicWriter{w, type};
    played.insert(static_cast<int>(i));
  }
  if (played.empty()) return Status::Error("bag " + bag + ": no topic to replay");
  reader->SetFilter(played);

  // Discovery: wait for a first subscriber on any topic.
  const auto wait_end =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(options.wait_for_subscriber_s));
  while (Clock::now() < wait_end && !(stop && *stop)) {
    bool matched = false;
    for (int i : played) {
      dds_publication_matched_status_t st{};
      if (dds_get_publication_matched_status(writers[i].writer, &st) == 0 && st.current_count > 0)
        matched = true;
    }
    if (matched) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the others match too
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }

  while (true) {
    const auto t0 = Clock::now();
    int64_t first_ns = -1;
    BagMessage m;
    bool end = false;
    while (!(stop && *stop)) {
      KERF_RETURN_IF_ERROR(reader->Next(&m, &end));
      if (end) break;
      if (first_ns < 0) first_ns = m.timestamp_ns;
      const auto due =
          t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                   (m.timestamp_ns - first_ns) * 1e-9 / options.rate));
      while (Clock::now() < due && !(stop && *stop))
        std::this_thread::sleep_for(
            std::min<Clock::duration>(due - Clock::now(), std::chrono::milliseconds(50)));
      const TopicWriter& w = writers[m.topic];
      CdrSample sample(w.type);
      if (!sample.Decode(m.data).ok() || dds_write(w.writer, sample.get()) < 0) {
        ++stats->skipped;
        continue;
      }
      ++stats->published;
    }
    if (!options.loop || (stop && *stop)) break;
    ++stats->loops;
    KERF_RETURN_IF_ERROR(reader->Rewind());
  }
  // Reliable subscribers get the tail before the participant goes.
  for (int i : played) dds_wait_for_acks(writers[i].writer, DDS_SECS(2));
  return Status::Ok();
}

}  // namespace kerf::record
