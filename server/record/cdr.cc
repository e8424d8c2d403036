#include "server/record/cdr.h"

#include <dds/ddsi/ddsi_cdrstream.h>

#include <cstring>

namespace kerf::record {
namespace {

constexpr uint32_t kXcdr1 = 1;  // CDR_ENC_VERSION_1 (q_protocol.h)
constexpr size_t kHeaderSize = 4;

}  // namespace

Status CdrSerialize(const dds_topic_descriptor_t* type, const void* sample, Bytes* out) {
  dds_ostreamLE_t os;
  dds_ostreamLE_init(&os, 0, kXcdr1);
  if (!dds_stream_writeLE(&os, static_cast<const char*>(sample), type->m_ops)) {
    dds_ostreamLE_fini(&os);
    return Status::Error(std::string("CDR: cannot serialize a ") + type->m_typename);
  }
  out->resize(kHeaderSize + os.x.m_index);
  (*out)[0] = 0x00;  // encapsulation: CDR_LE
  (*out)[1] = 0x01;
  (*out)[2] = 0x00;  // options
  (*out)[3] = 0x00;
  if (os.x.m_index > 0) std::memcpy(out->data() + kHeaderSize, os.x.m_buffer, os.x.m_index);
  dds_ostreamLE_fini(&os);
  return Status::Ok();
}

CdrSample::CdrSample(const dds_topic_descriptor_t* type)
    : type_(type), sample_(dds_alloc(type->m_size)) {}

CdrSample::~CdrSample() {
  Clear();
  dds_free(sample_);
}

void CdrSample::Clear() {
  if (filled_) dds_sample_free(sample_, type_, DDS_FREE_CONTENTS);
  std::memset(sample_, 0, type_->m_size);
  filled_ = false;
}

Status CdrSample::Decode(const uint8_t* data, size_t size) {
  Clear();
  const std::string what = std::string("CDR ") + type_->m_typename + ": ";
  if (size < kHeaderSize) return Status::Error(what + "shorter than the 4-byte header");
  if (data[0] != 0x00 || (data[1] != 0x00 && data[1] != 0x01))
    return Status::Error(what + "not plain CDR (encapsulation " + std::to_string(data[0]) + " " +
                         std::to_string(data[1]) + ")");
  const bool little_endian = data[1] == 0x01;
  const bool bswap = little_endian != (DDSRT_ENDIAN == DDSRT_LITTLE_ENDIAN);
  const size_t body = size - kHeaderSize;
  if (body > UINT32_MAX) return Status::Error(what + "message too large");
  // The normalizer byte-swaps in place: work on a copy.
  std::vector<char> buffer(data + kHeaderSize, data + size);
  uint32_t offset = 0;
  if (dds_stream_normalize_data(buffer.data(), &offset, static_cast<uint32_t>(body), bswap, kXcdr1,
                                type_->m_ops) == nullptr)
    return Status::Error(what + "malformed (" + std::to_string(body) + " bytes)");
  dds_istream_t is;
  dds_istream_init(&is, static_cast<uint32_t>(body), buffer.data(), kXcdr1);
  dds_stream_read(&is, static_cast<char*>(sample_), type_->m_ops);
  dds_istream_fini(&is);
  filled_ = true;
  return Status::Ok();
}

}  // namespace kerf::record
