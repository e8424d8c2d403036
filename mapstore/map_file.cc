#include "mapstore/map_file.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <set>
#include <sstream>

#include "mapstore/crc32.h"
#include "mapstore/proto/kerf_map.pb.h"
#include "server/core/atomic_file.h"
#include "server/core/marker_families.h"

namespace kerf {
namespace {

// "KMAP", then CR LF SUB LF like PNG: text-mode transfers and truncation to a
// text file are caught by the magic alone.
constexpr char kMagic[8] = {'K', 'M', 'A', 'P', '\r', '\n', '\x1a', '\n'};
// The payload must fit Protobuf's 2 GiB message limit.
constexpr uint64_t kMaxPayload = (uint64_t{1} << 31) - 1;

void PutU16(char* p, uint16_t v) {
  for (int i = 0; i < 2; ++i) p[i] = static_cast<char>((v >> (8 * i)) & 0xFF);
}
void PutU32(char* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<char>((v >> (8 * i)) & 0xFF);
}
void PutU64(char* p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<char>((v >> (8 * i)) & 0xFF);
}
uint64_t GetLE(const char* p, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) v |= uint64_t{static_cast<unsigned char>(p[i])} << (8 * i);
  return v;
}

bool Finite(double v) { return std::isfinite(v); }
bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }

std::string Format(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return s.str();
}

// A rigid pose near the beam: finite, a rotation (orthonormal, det +1), a
// translation within kMaxMapExtent.
Status CheckPose(const Rigid3d& T, const std::string& field) {
  if (!T.matrix().allFinite()) return Status::Error(field + ": non-finite pose");
  const Eigen::Matrix3d R = T.linear();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
      R.determinant() < 0) {
    return Status::Error(field + ": not a rotation");
  }
  if (T.translation().cwiseAbs().maxCoeff() > kMaxMapExtent) {
    return Status::Error(field + ": position " + Format(T.translation()) + " is more than " +
                         std::to_string(int(kMaxMapExtent)) + " m from the beam origin");
  }
  return Status::Ok();
}

void ToProto(const Rigid3d& T, mapfile::Pose* pose) {
  Eigen::Quaterniond q(T.linear());
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;
  pose->mutable_t()->set_x(T.translation().x());
  pose->mutable_t()->set_y(T.translation().y());
  pose->mutable_t()->set_z(T.translation().z());
  pose->set_qx(q.x());
  pose->set_qy(q.y());
  pose->set_qz(q.z());
  pose->set_qw(q.w());
}

Status FromProto(const mapfile::Pose& pose, const std::string& field, Rigid3d* T) {
  const Eigen::Vector3d t(pose.t().x(), pose.t().y(), pose.t().z());
  Eigen::Quaterniond q(pose.qw(), pose.qx(), pose.qy(), pose.qz());  // Eigen: w first
  const double norm = q.norm();
  if (!t.allFinite() || !std::isfinite(norm)) {
    return Status::Error(field + ": pose has non-finite values");
  }
  // Written normalised; anything far from unit length is not a rotation.
  if (std::abs(norm - 1.0) > 1e-6) {
    return Status::Error(field + ": quaternion norm " + std::to_string(norm) + " is not 1");
  }
  q.normalize();
  *T = Rigid3d::Identity();
  T->linear() = q.toRotationMatrix();
  T->translation() = t;
  return Status::Ok();
}

int ExpectedParams(CameraModelType model) { return model == CameraModelType::kFisheye ? 8 : 12; }

void ToProto(const BeamMap& map, mapfile::BeamMapFile* file) {
  file->set_format_major(kMapFormatMajor);
  file->set_format_minor(kMapFormatMinor);
  file->set_beam_id(map.beam_id);
  file->set_family(map.family);
  file->set_tag_size(map.tag_size);
  for (const MapMarker& m : map.markers) {
    mapfile::Marker* pm = file->add_markers();
    pm->set_id(m.id);
    ToProto(m.T_beam_marker, pm->mutable_t_beam_marker());
    for (const Eigen::Vector3d& c : m.corners) {
      for (int k = 0; k < 3; ++k) pm->add_corners_beam(c[k]);
    }
  }
  for (const Keyframe& kf : map.keyframes) {
    mapfile::Keyframe* pk = file->add_keyframes();
    pk->set_frame_index(kf.frame_index);
    pk->set_timestamp(kf.timestamp);
    ToProto(kf.T_beam_camera, pk->mutable_t_beam_camera());
    for (const MarkerObservation& o : kf.observations) {
      mapfile::MarkerObservation* po = pk->add_observations();
      po->set_marker_id(o.marker_id);
      for (const Eigen::Vector2d& c : o.corners) {
        po->add_corners_px(c.x());
        po->add_corners_px(c.y());
      }
    }
    for (const KeypointObservation& o : kf.keypoint_observations) {
      mapfile::KeypointObservation* po = pk->add_keypoint_observations();
      po->set_keypoint(uint32_t(o.keypoint));
      po->set_u(o.pixel.x());
      po->set_v(o.pixel.y());
      po->set_octave(uint32_t(o.octave));
    }
  }
  for (const Keypoint& kp : map.keypoints) {
    mapfile::Keypoint* pk = file->add_keypoints();
    pk->mutable_position_beam()->set_x(kp.position_beam.x());
    pk->mutable_position_beam()->set_y(kp.position_beam.y());
    pk->mutable_position_beam()->set_z(kp.position_beam.z());
    pk->set_orb_descriptor(std::string(kp.descriptor.begin(), kp.descriptor.end()));
  }
  mapfile::Camera* cam = file->mutable_camera();
  cam->set_model(map.camera.model == CameraModelType::kFisheye ? "fisheye" : "pinhole");
  cam->set_width(map.camera.width);
  cam->set_height(map.camera.height);
  for (double p : map.camera.params) cam->add_params(p);
  cam->set_num_distortion(map.camera.num_distortion);
  file->set_created_unix(map.created_unix);
  file->set_software_version(map.software_version);
}

Status FromProto(const mapfile::BeamMapFile& file, BeamMap* map) {
  BeamMap out;
  out.beam_id = file.beam_id();
  out.family = file.family();
  out.tag_size = file.tag_size();
  out.markers.reserve(file.markers_size());
  for (int i = 0; i < file.markers_size(); ++i) {
    const mapfile::Marker& pm = file.markers(i);
    const std::string field =
        "markers[" + std::to_string(i) + "] (id " + std::to_string(pm.id()) + ")";
    MapMarker m;
    m.id = pm.id();
    KERF_RETURN_IF_ERROR(FromProto(pm.t_beam_marker(), field + ".T_beam_marker", &m.T_beam_marker));
    if (pm.corners_beam_size() != 12) {
      return Status::Error(field + ".corners_beam: " + std::to_string(pm.corners_beam_size()) +
                           " values, expected 12 (4 corners x 3)");
    }
    for (int c = 0; c < 4; ++c) {
      m.corners[c] = Eigen::Vector3d(pm.corners_beam(3 * c), pm.corners_beam(3 * c + 1),
                                     pm.corners_beam(3 * c + 2));
    }
    out.markers.push_back(m);
  }
  out.keyframes.reserve(file.keyframes_size());
  for (int i = 0; i < file.keyframes_size(); ++i) {
    const mapfile::Keyframe& pk = file.keyframes(i);
    const std::string field = "keyframes[" + std::to_string(i) + "]";
    Keyframe kf;
    kf.frame_index = pk.frame_index();
    kf.timestamp = pk.timestamp();
    KERF_RETURN_IF_ERROR(
        FromProto(pk.t_beam_camera(), field + ".T_beam_camera", &kf.T_beam_camera));
    kf.observations.reserve(pk.observations_size());
    for (int j = 0; j < pk.observations_size(); ++j) {
      const mapfile::MarkerObservation& po = pk.observations(j);
      if (po.corners_px_size() != 8) {
        return Status::Error(field + ".observations[" + std::to_string(j) +
                             "].corners_px: " + std::to_string(po.corners_px_size()) +
                             " values, expected 8 (4 corners x 2)");
      }
      MarkerObservation o;
      o.marker_id = po.marker_id();
      for (int c = 0; c < 4; ++c) {
        o.corners[c] = Eigen::Vector2d(po.corners_px(2 * c), po.corners_px(2 * c + 1));
      }
      kf.observations.push_back(o);
    }
    kf.keypoint_observations.reserve(pk.keypoint_observations_size());
    for (const mapfile::KeypointObservation& po : pk.keypoint_observations()) {
      KeypointObservation o;
      // Values too large for an int become -1 and fail ValidateBeamMap below.
      o.keypoint =
          po.keypoint() > uint32_t(std::numeric_limits<int>::max()) ? -1 : int(po.keypoint());
      o.pixel = Eigen::Vector2d(po.u(), po.v());
      o.octave = po.octave() > 31u ? -1 : int(po.octave());
      kf.keypoint_observations.push_back(o);
    }
    out.keyframes.push_back(std::move(kf));
  }
  out.keypoints.reserve(file.keypoints_size());
  for (const mapfile::Keypoint& pk : file.keypoints()) {
    Keypoint kp;
    kp.position_beam =
        Eigen::Vector3d(pk.position_beam().x(), pk.position_beam().y(), pk.position_beam().z());
    kp.descriptor.assign(pk.orb_descriptor().begin(), pk.orb_descriptor().end());
    out.keypoints.push_back(std::move(kp));
  }
  const mapfile::Camera& cam = file.camera();
  if (cam.model() == "fisheye") {
    out.camera.model = CameraModelType::kFisheye;
  } else if (cam.model() == "pinhole" || cam.model().empty()) {
    out.camera.model = CameraModelType::kPinholeRadTan;
  } else {
    return Status::Error("camera.model: unknown model '" + cam.model() +
                         "' (expected pinhole or fisheye)");
  }
  out.camera.width = cam.width();
  out.camera.height = cam.height();
  out.camera.params.assign(cam.params().begin(), cam.params().end());
  out.camera.num_distortion = cam.num_distortion();
  out.created_unix = file.created_unix();
  out.software_version = file.software_version();
  KERF_RETURN_IF_ERROR(ValidateBeamMap(out));
  *map = std::move(out);
  return Status::Ok();
}

}  // namespace

Status ValidateBeamMap(const BeamMap& map) {
  if (!(map.tag_size > 0.0) || !(map.tag_size <= kMaxMapTagSize)) {
    return Status::Error("tag_size: " + std::to_string(map.tag_size) + " m, must be in (0, " +
                         std::to_string(kMaxMapTagSize) + "]");
  }
  if (map.family.empty()) {
    return Status::Error("family: empty (the marker family of the tags, e.g. stag-hd11)");
  }
  if (!IsKnownMarkerFamily(map.family)) {
    return Status::Error("family: '" + map.family +
                         "' is not a marker family Kerf knows (stag-hd11..stag-hd23, "
                         "apriltag-36h11, aruco-4x4_50, ...)");
  }
  if (map.markers.empty()) return Status::Error("markers: the map has no markers");
  std::set<int> ids;
  for (size_t i = 0; i < map.markers.size(); ++i) {
    const MapMarker& m = map.markers[i];
    const std::string field =
        "markers[" + std::to_string(i) + "] (id " + std::to_string(m.id) + ")";
    if (m.id < 0) return Status::Error(field + ": negative marker id");
    if (!ids.insert(m.id).second) return Status::Error(field + ": duplicate marker id");
    KERF_RETURN_IF_ERROR(CheckPose(m.T_beam_marker, field + ".T_beam_marker"));
    for (const Eigen::Vector3d& c : m.corners) {
      if (!Finite(c)) return Status::Error(field + ": non-finite corner");
      if (c.cwiseAbs().maxCoeff() > kMaxMapExtent) {
        return Status::Error(field + ": corner " + Format(c) + " is more than " +
                             std::to_string(int(kMaxMapExtent)) + " m from the beam origin");
      }
    }
    // The pose and the corners are two copies of one thing: a map whose
    // copies disagree is corrupt (or edited), whichever one is right.
    const std::array<Eigen::Vector3d, 4> from_pose = MarkerCorners(m.T_beam_marker, map.tag_size);
    double worst = 0.0;
    for (int c = 0; c < 4; ++c) worst = std::max(worst, (from_pose[c] - m.corners[c]).norm());
    if (worst > CornerPoseTolerance(map.tag_size)) {
      return Status::Error(field + ": its corners are " + std::to_string(worst * 1000.0) +
                           " mm from where its pose and the tag size put them (tolerance " +
                           std::to_string(CornerPoseTolerance(map.tag_size) * 1000.0) + " mm)");
    }
  }
  for (size_t i = 0; i < map.keyframes.size(); ++i) {
    const Keyframe& kf = map.keyframes[i];
    const std::string field = "keyframes[" + std::to_string(i) + "]";
    if (!kf.T_beam_camera.matrix().allFinite() || !Finite(kf.timestamp)) {
      return Status::Error(field + ": non-finite pose or timestamp");
    }
    KERF_RETURN_IF_ERROR(CheckPose(kf.T_beam_camera, field + ".T_beam_camera"));
    for (size_t j = 0; j < kf.observations.size(); ++j) {
      const MarkerObservation& o = kf.observations[j];
      const std::string obs = field + ".observations[" + std::to_string(j) + "]";
      if (!ids.count(o.marker_id)) {
        return Status::Error(obs + ": marker " + std::to_string(o.marker_id) +
                             " is not one of the map's markers");
      }
      for (const Eigen::Vector2d& c : o.corners) {
        if (!c.allFinite()) return Status::Error(field + ": non-finite observed corner");
        if (c.cwiseAbs().maxCoeff() > kMaxObservedPixel) {
          return Status::Error(obs + ": corner (" + std::to_string(c.x()) + ", " +
                               std::to_string(c.y()) + ") px is not in any image");
        }
      }
    }
    for (size_t j = 0; j < kf.keypoint_observations.size(); ++j) {
      const KeypointObservation& o = kf.keypoint_observations[j];
      const std::string obs = field + ".keypoint_observations[" + std::to_string(j) + "]";
      if (o.keypoint < 0 || size_t(o.keypoint) >= map.keypoints.size()) {
        return Status::Error(obs + ": keypoint index " + std::to_string(o.keypoint) +
                             " is not one of the map's " + std::to_string(map.keypoints.size()) +
                             " keypoints");
      }
      if (!o.pixel.allFinite()) return Status::Error(obs + ": non-finite pixel");
      if (o.octave < 0) return Status::Error(obs + ": octave out of range (0-31)");
    }
  }
  for (size_t i = 0; i < map.keypoints.size(); ++i) {
    const Keypoint& kp = map.keypoints[i];
    const std::string field = "keypoints[" + std::to_string(i) + "]";
    if (!Finite(kp.position_beam)) return Status::Error(field + ": non-finite position");
    if (kp.position_beam.cwiseAbs().maxCoeff() > kMaxMapExtent) {
      return Status::Error(field + ": position " + Format(kp.position_beam) + " is more than " +
                           std::to_string(int(kMaxMapExtent)) + " m from the beam origin");
    }
    if (!kp.descriptor.empty() && kp.descriptor.size() != 32) {
      return Status::Error(field + ": descriptor of " + std::to_string(kp.descriptor.size()) +
                           " bytes, ORB's has 32");
    }
  }
  // An imported marker map may carry no calibration: empty params are allowed.
  const Camera& cam = map.camera;
  if (!cam.params.empty()) {
    const int expected = ExpectedParams(cam.model);
    if (static_cast<int>(cam.params.size()) != expected) {
      return Status::Error(std::string("camera.params: ") + std::to_string(cam.params.size()) +
                           " values, the " +
                           (cam.model == CameraModelType::kFisheye ? "fisheye" : "pinhole") +
                           " model has " + std::to_string(expected));
    }
    for (double p : cam.params) {
      if (!Finite(p)) return Status::Error("camera.params: non-finite value");
    }
    if (cam.width <= 0 || cam.height <= 0) {
      return Status::Error("camera: image size " + std::to_string(cam.width) + "x" +
                           std::to_string(cam.height) + " must be positive");
    }
    std::string error;
    if (!cam.IsValid(&error)) return Status::Error("camera: " + error);
  }
  return Status::Ok();
}

Status EncodeMap(const BeamMap& map, std::string* bytes) {
  KERF_RETURN_IF_ERROR(ValidateBeamMap(map).WithContext("map of beam '" + map.beam_id + "'"));
  mapfile::BeamMapFile file;
  ToProto(map, &file);
  std::string payload;
  if (!file.SerializeToString(&payload)) {
    return Status::Error("map of beam '" + map.beam_id + "': Protobuf serialisation failed");
  }
  if (payload.size() > kMaxPayload) {
    return Status::Error("map of beam '" + map.beam_id + "': " + std::to_string(payload.size()) +
                         " bytes, more than the 2 GiB a .kmap payload may hold");
  }
  char header[kMapHeaderSize] = {};
  std::memcpy(header, kMagic, 8);
  PutU16(header + 8, static_cast<uint16_t>(kMapFormatMajor));
  PutU16(header + 10, static_cast<uint16_t>(kMapFormatMinor));
  PutU32(header + 12, 0);  // flags, reserved
  PutU64(header + 16, payload.size());
  PutU32(header + 24, Crc32(payload));
  PutU32(header + 28, Crc32(header, 28));
  bytes->assign(header, kMapHeaderSize);
  bytes->append(payload);
  return Status::Ok();
}

Status DecodeMap(const std::string& bytes, const std::string& source, BeamMap* map) {
  auto error = [&](const std::string& what) { return Status::Error(source + ": " + what); };
  const size_t magic_prefix = std::min<size_t>(bytes.size(), 8);
  if (bytes.empty()) return error("empty file, not a Kerf map (.kmap)");
  if (std::memcmp(bytes.data(), kMagic, magic_prefix) != 0) {
    return error("not a Kerf map (.kmap) file: bad magic bytes");
  }
  if (bytes.size() < kMapHeaderSize) {
    return error("truncated: " + std::to_string(bytes.size()) + " bytes, the header alone is " +
                 std::to_string(kMapHeaderSize));
  }
  const char* h = bytes.data();
  if (Crc32(h, 28) != static_cast<uint32_t>(GetLE(h + 28, 4))) {
    return error("header checksum mismatch: the file is corrupted");
  }
  const auto major = static_cast<uint32_t>(GetLE(h + 8, 2));
  const auto minor = static_cast<uint32_t>(GetLE(h + 10, 2));
  const std::string version = std::to_string(major) + "." + std::to_string(minor);
  if (major > kMapFormatMajor) {
    return error("format version " + version + " is newer than this reader (major " +
                 std::to_string(kMapFormatMajor) + "); upgrade kerf to read it");
  }
  if (major == 0) return error("format version " + version + " is not a released format");
  const uint64_t length = GetLE(h + 16, 8);
  if (length > kMaxPayload) {
    return error("header claims a " + std::to_string(length) + "-byte payload, more than 2 GiB");
  }
  const uint64_t available = bytes.size() - kMapHeaderSize;
  if (length > available) {
    return error("truncated: payload is " + std::to_string(available) + " of " +
                 std::to_string(length) + " bytes");
  }
  if (length < available) {
    return error(std::to_string(available - length) + " unexpected bytes after the payload");
  }
  const std::string_view payload(bytes.data() + kMapHeaderSize, length);
  if (Crc32(payload) != static_cast<uint32_t>(GetLE(h + 24, 4))) {
    return error("payload checksum mismatch: the file is corrupted");
  }
  mapfile::BeamMapFile file;
  if (!file.ParseFromArray(payload.data(), static_cast<int>(payload.size()))) {
    return error("payload is not a valid BeamMapFile message (format " + version + ")");
  }
  if (file.format_major() != major) {
    return error("header says format " + version + " but the payload says major " +
                 std::to_string(file.format_major()));
  }
  return FromProto(file, map).WithContext(source);
}

Status WriteMapFile(const std::string& path, const BeamMap& map) {
  std::string bytes;
  KERF_RETURN_IF_ERROR(EncodeMap(map, &bytes).WithContext(path));
  return WriteFileAtomically(path, bytes);
}

Status ReadMapFile(const std::string& path, BeamMap* map) {
  std::string bytes;
  KERF_RETURN_IF_ERROR(ReadFileToString(path, &bytes));
  return DecodeMap(bytes, path, map);
}

}  // namespace kerf
