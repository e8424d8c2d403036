// CDR (XCDR1, the encoding ROS 2 and rosbag2 use) of samples of Kerf's IDL
// types, by Cyclone DDS's own serializer driven by the idlc-generated type
// descriptors: no hand-written encoder. A serialized message carries the
// 4-byte encapsulation header (00 01 00 00 = little-endian CDR), as ROS 2's
// serialized messages and rosbag2's `data` column do.
//
// DDS-facing header (includes Cyclone's C API): for kerf_record's and the
// tools' DDS code, never for a public Kerf header.
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <string>
#include <vector>

#include "server/core/status.h"

namespace kerf::record {

using Bytes = std::vector<uint8_t>;

// Serializes `sample` (a C struct of type `type`) to little-endian XCDR1.
Status CdrSerialize(const dds_topic_descriptor_t* type, const void* sample, Bytes* out);

// A sample of `type` decoded from CDR, freed on destruction. Decode()
// validates the bytes first (Cyclone's normalizer: lengths, bounds, booleans)
// so a corrupt or crafted message is an error, never a crash.
class CdrSample {
 public:
  explicit CdrSample(const dds_topic_descriptor_t* type);
  ~CdrSample();
  CdrSample(const CdrSample&) = delete;
  CdrSample& operator=(const CdrSample&) = delete;

  Status Decode(const uint8_t* data, size_t size);
  Status Decode(const Bytes& bytes) { return Decode(bytes.data(), bytes.size()); }
  const void* get() const { return sample_; }
  template <typename T>
  const T* as() const {
    return static_cast<const T*>(sample_);
  }

 private:
  void Clear();
  const dds_topic_descriptor_t* type_;
  void* sample_;
  bool filled_ = false;
};

}  // namespace kerf::record
