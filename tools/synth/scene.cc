#include "tools/synth/scene.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <type_traits>

#include "server/core/calibration_io.h"
#include "tools/synth/scene_check.h"

namespace kerf::synth {
namespace {

using nlohmann::json;

// A JSON number that converts to T exactly.
template <typename T>
bool IsIntegerIn(const json& v) {
  if (v.is_number_unsigned()) {
    return v.get<uint64_t>() <= static_cast<uint64_t>(std::numeric_limits<T>::max());
  }
  if (v.is_number_integer()) {
    const int64_t i = v.get<int64_t>();
    if (std::is_unsigned_v<T>) return i >= 0;
    return i >= static_cast<int64_t>(std::numeric_limits<T>::min()) &&
           i <= static_cast<int64_t>(std::numeric_limits<T>::max());
  }
  const double d = v.get<double>();
  return std::isfinite(d) && d == std::floor(d) &&
         d >= static_cast<double>(std::numeric_limits<T>::min()) &&
         d < static_cast<double>(std::numeric_limits<T>::max()) + 1.0;
}

template <typename T>
struct IsVector : std::false_type {};
template <typename U>
struct IsVector<std::vector<U>> : std::true_type {};

// False when v holds a number (or numbers) that T cannot hold exactly.
template <typename T>
bool NumbersFit(const json& v) {
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    return !v.is_number() || IsIntegerIn<T>(v);
  } else if constexpr (IsVector<T>::value) {
    if (!v.is_array()) return true;
    for (const json& e : v) {
      if (!NumbersFit<typename T::value_type>(e)) return false;
    }
    return true;
  } else {
    return true;
  }
}

// Reads the fields of one JSON object, remembering which keys were used so
// that unknown (misspelt) keys are reported by Finish().
class ObjectReader {
 public:
  ObjectReader(const json& j, std::string where) : j_(j), where_(std::move(where)) {
    if (!j_.is_object()) status_ = Status::Error(where_ + ": expected a JSON object");
  }

  template <typename T>
  void Get(const std::string& key, T* out) {
    if (!status_.ok() || !j_.contains(key)) return;
    used_.insert(key);
    // nlohmann converts 1e20 or -1 into an int/uint64 by a plain cast
    // (undefined or wrapped): integers must be whole and in range.
    if (!NumbersFit<T>(j_.at(key))) {
      status_ = Status::Error(where_ + "." + key + ": " + j_.at(key).dump() +
                              " is not an integer in range for this field");
      return;
    }
    try {
      *out = j_.at(key).get<T>();
    } catch (const std::exception& e) {
      status_ = Status::Error(where_ + "." + key + ": wrong type (" + e.what() + ")");
    }
  }
  void GetVec3(const std::string& key, Eigen::Vector3d* out) {
    std::vector<double> v;
    if (!status_.ok() || !j_.contains(key)) return;
    Get(key, &v);
    if (status_.ok() && v.size() != 3) {
      status_ = Status::Error(where_ + "." + key + ": expected 3 numbers");
    } else if (status_.ok()) {
      *out = Eigen::Vector3d(v[0], v[1], v[2]);
    }
  }
  const json* Child(const std::string& key) {
    if (!status_.ok() || !j_.contains(key)) return nullptr;
    used_.insert(key);
    return &j_.at(key);
  }
  void Fail(const std::string& key, const std::string& message) {
    if (status_.ok()) status_ = Status::Error(where_ + "." + key + ": " + message);
  }
  void Merge(const Status& s) {
    if (status_.ok() && !s.ok()) status_ = s;
  }
  Status Finish() {
    if (!status_.ok()) return status_;
    for (auto it = j_.begin(); it != j_.end(); ++it) {
      if (!used_.count(it.key())) return Status::Error(where_ + ": unknown key '" + it.key() + "'");
    }
    return Status::Ok();
  }
  const std::string& where() const { return where_; }

 private:
  const json& j_;
  std::string where_;
  std::set<std::string> used_;
  Status status_;
};

bool OneOf(const std::string& v, std::initializer_list<const char*> options) {
  for (const char* o : options) {
    if (v == o) return true;
  }
  return false;
}

Status ParseCamera(const json& j, const std::string& where, const std::string& base_dir,
                   Camera* camera) {
  ObjectReader r(j, where);
  std::string preset, calib, model = "pinhole";
  r.Get("preset", &preset);
  r.Get("calib", &calib);
  if (!preset.empty()) {
    if (preset == "pinhole-1280x720") {
      *camera = DefaultPinholeCamera();
    } else if (preset == "fisheye-1280x720") {
      *camera = DefaultFisheyeCamera();
    } else {
      r.Fail("preset", "unknown '" + preset + "' (pinhole-1280x720, fisheye-1280x720)");
    }
  }
  if (!calib.empty()) {
    std::filesystem::path path(calib);
    if (path.is_relative() && !base_dir.empty()) path = std::filesystem::path(base_dir) / path;
    r.Merge(ReadCalibration(path.string(), camera).WithContext(where + ".calib"));
  }
  if (j.is_object() && (j.contains("fx") || j.contains("width"))) {
    int width = camera->width, height = camera->height;
    double fx = camera->params.empty() ? 0 : camera->fx(), fy = 0, cx = 0, cy = 0;
    fy = camera->params.empty() ? 0 : camera->fy();
    cx = camera->params.empty() ? 0 : camera->cx();
    cy = camera->params.empty() ? 0 : camera->cy();
    std::vector<double> distortion;
    r.Get("model", &model);
    r.Get("width", &width);
    r.Get("height", &height);
    r.Get("fx", &fx);
    r.Get("fy", &fy);
    r.Get("cx", &cx);
    r.Get("cy", &cy);
    r.Get("distortion", &distortion);
    if (model == "pinhole") {
      *camera = Camera::Pinhole(width, height, fx, fy, cx, cy, distortion);
    } else if (model == "fisheye") {
      *camera = Camera::Fisheye(width, height, fx, fy, cx, cy, distortion);
    } else {
      r.Fail("model", "'" + model + "' is not pinhole or fisheye");
    }
  } else {
    r.Get("model", &model);
  }
  KERF_RETURN_IF_ERROR(r.Finish());
  std::string error;
  if (!camera->IsValid(&error)) return Status::Error(where + ": " + error);
  return Status::Ok();
}

Status ParseJoint(const json& j, const std::string& where, JointSpec* joint) {
  ObjectReader r(j, where);
  r.Get("type", &joint->type);
  r.Get("x", &joint->x);
  r.Get("length", &joint->length);
  r.Get("depth", &joint->depth);
  r.Get("face", &joint->face);
  r.Get("end", &joint->end);
  r.Get("angle_deg", &joint->angle_deg);
  r.GetVec3("centre", &joint->centre);
  r.GetVec3("size", &joint->size);
  r.GetVec3("rotation_deg", &joint->rotation_deg);
  r.Get("from_frame", &joint->from_frame);
  if (!OneOf(joint->type, {"half-lap", "cross-lap", "notch", "scarf", "box"})) {
    r.Fail("type", "'" + joint->type + "' is not half-lap, cross-lap, notch, scarf or box");
  }
  if (!OneOf(joint->face, {"top", "bottom", "+y", "-y"}))
    r.Fail("face", "must be top, bottom, +y or -y");
  if (!OneOf(joint->end, {"+x", "-x"})) r.Fail("end", "must be +x or -x");
  if (joint->type == "box" && (joint->size.array() <= 0).any()) r.Fail("size", "must be positive");
  if (joint->type != "box" && (!(joint->length > 0) || !(joint->depth > 0))) {
    r.Fail("length", "length and depth must be positive");
  }
  return r.Finish();
}

}  // namespace

Camera DefaultPinholeCamera() {
  return Camera::Pinhole(1280, 720, 900, 900, 639.5, 359.5, {0.02, -0.01, 0, 0, 0});
}

Camera DefaultFisheyeCamera() {
  // Equidistant-like lens: 640 px from the centre is ~66 degrees.
  return Camera::Fisheye(1280, 720, 560, 560, 641.2, 358.7, {0.02, -0.004, 0.0008, -0.0001});
}

Status ParseScene(const std::string& json_text, const std::string& source, Scene* scene) {
  json j;
  try {
    j = json::parse(json_text);
  } catch (const std::exception& e) {
    return Status::Error(source + ": not valid JSON: " + e.what());
  }
  const std::string base_dir = std::filesystem::path(source).parent_path().string();
  Scene s;
  s.camera = DefaultPinholeCamera();
  ObjectReader r(j, source);
  r.Get("name", &s.name);
  r.Get("seed", &s.seed);
  r.Get("background", &s.background);
  if (!OneOf(s.background, {"workshop", "plain"}))
    r.Fail("background", "must be workshop or plain");
  if (const json* beam = r.Child("beam")) {
    ObjectReader b(*beam, source + ".beam");
    b.GetVec3("size", &s.beam_size);
    if ((s.beam_size.array() <= 0).any()) b.Fail("size", "must be positive");
    if (const json* joints = b.Child("joints")) {
      if (!joints->is_array()) {
        b.Fail("joints", "expected an array");
      } else {
        for (size_t i = 0; i < joints->size(); ++i) {
          JointSpec joint;
          b.Merge(
              ParseJoint((*joints)[i], source + ".beam.joints[" + std::to_string(i) + "]", &joint));
          s.joints.push_back(joint);
        }
      }
    }
    r.Merge(b.Finish());
  }
  if (const json* tags = r.Child("tags")) {
    ObjectReader t(*tags, source + ".tags");
    t.Get("family", &s.tags.family);
    t.Get("size", &s.tags.size);
    t.Get("pitch", &s.tags.pitch);
    t.Get("layout", &s.tags.layout);
    t.Get("density", &s.tags.density);
    t.Get("faces", &s.tags.faces);
    t.Get("first_id", &s.tags.first_id);
    t.Get("curvature", &s.tags.curvature);
    t.Get("end_margin", &s.tags.end_margin);
    t.Get("x_ranges", &s.tags.x_ranges);
    t.Get("joint_faces", &s.tags.joint_faces);
    for (const auto& range : s.tags.x_ranges) {
      if (!(range[0] < range[1]))
        t.Fail("x_ranges", "each range must be [x_min, x_max] with x_min < x_max");
    }
    if (!OneOf(s.tags.layout, {"stripe", "ring"})) t.Fail("layout", "must be stripe or ring");
    if (!OneOf(s.tags.density, {"low", "high"})) t.Fail("density", "must be low or high");
    if (!(s.tags.size > 0)) t.Fail("size", "must be positive");
    for (const std::string& f : s.tags.faces) {
      if (!OneOf(f, {"top", "bottom", "+y", "-y"}))
        t.Fail("faces", "'" + f + "' is not top, bottom, +y or -y");
    }
    r.Merge(t.Finish());
  }
  if (const json* damage = r.Child("damage")) {
    if (!damage->is_array()) r.Fail("damage", "expected an array");
    for (size_t i = 0; damage->is_array() && i < damage->size(); ++i) {
      ObjectReader d((*damage)[i], source + ".damage[" + std::to_string(i) + "]");
      TagDamageSpec spec;
      d.Get("ids", &spec.ids);
      d.Get("from_frame", &spec.from_frame);
      d.Get("kind", &spec.kind);
      if (!OneOf(spec.kind, {"removed", "scratched"}))
        d.Fail("kind", "must be removed or scratched");
      r.Merge(d.Finish());
      s.damage.push_back(spec);
    }
  }
  if (const json* camera = r.Child("camera")) {
    r.Merge(ParseCamera(*camera, source + ".camera", base_dir, &s.camera));
  }
  if (const json* traj = r.Child("trajectory")) {
    TrajectorySpec& t = s.trajectory;
    ObjectReader tr(*traj, source + ".trajectory");
    tr.Get("type", &t.type);
    tr.Get("frames", &t.frames);
    tr.Get("fps", &t.fps);
    tr.Get("start_time", &t.start_time);
    tr.Get("distance_min", &t.distance_min);
    tr.Get("distance_max", &t.distance_max);
    tr.Get("orbit_min_deg", &t.orbit_min_deg);
    tr.Get("orbit_max_deg", &t.orbit_max_deg);
    tr.Get("passes", &t.passes);
    tr.Get("sweep_reach", &t.sweep_reach);
    tr.Get("shake", &t.shake);
    tr.Get("face", &t.face);
    tr.Get("x", &t.x);
    tr.Get("distance_start", &t.distance_start);
    tr.Get("distance_end", &t.distance_end);
    tr.Get("tilt_deg", &t.tilt_deg);
    tr.Get("vibration", &t.vibration);
    tr.Get("vibration_scale", &t.vibration_scale);
    if (!OneOf(t.type, {"mapping", "fabrication", "orbit"}))
      tr.Fail("type", "must be mapping, fabrication or orbit");
    if (t.frames < 1) tr.Fail("frames", "must be >= 1");
    if (!(t.fps > 0)) tr.Fail("fps", "must be positive");
    if (t.passes < 1) tr.Fail("passes", "must be >= 1");
    if (!(t.sweep_reach > 0) || t.sweep_reach > 1.0) tr.Fail("sweep_reach", "must be in (0, 1]");
    if (!(t.distance_min > 0) || !(t.distance_max >= t.distance_min))
      tr.Fail("distance_min", "need 0 < distance_min <= distance_max");
    if (!(t.distance_start > 0) || !(t.distance_end > 0))
      tr.Fail("distance_start", "distances must be positive");
    if (!OneOf(t.face, {"top", "bottom", "+y", "-y"}))
      tr.Fail("face", "must be top, bottom, +y or -y");
    if (!OneOf(t.vibration, {"none", "drill", "circular-saw", "saber-saw"})) {
      tr.Fail("vibration", "must be none, drill, circular-saw or saber-saw");
    }
    r.Merge(tr.Finish());
  }
  if (const json* fx = r.Child("effects")) {
    EffectsSpec& e = s.effects;
    ObjectReader er(*fx, source + ".effects");
    er.Get("supersampling", &e.supersampling);
    er.Get("noise_sigma", &e.noise_sigma);
    er.Get("exposure_s", &e.exposure_s);
    er.Get("blur_samples", &e.blur_samples);
    er.Get("vignetting", &e.vignetting);
    er.Get("exposure_variation", &e.exposure_variation);
    er.Get("tool_head", &e.tool_head);
    er.Get("chips", &e.chips);
    er.Get("rolling_shutter_line_s", &e.rolling_shutter_line_s);
    if (const json* moves = er.Child("beam_moves")) {
      for (size_t i = 0; moves->is_array() && i < moves->size(); ++i) {
        ObjectReader m((*moves)[i], source + ".effects.beam_moves[" + std::to_string(i) + "]");
        BeamMoveSpec move;
        m.Get("frame", &move.frame);
        m.GetVec3("translation", &move.translation);
        m.GetVec3("rotation_deg", &move.rotation_deg);
        er.Merge(m.Finish());
        e.beam_moves.push_back(move);
      }
    }
    if (e.supersampling < 1 || e.supersampling > 8) er.Fail("supersampling", "must be in [1, 8]");
    if (e.blur_samples < 1 || e.blur_samples > 32) er.Fail("blur_samples", "must be in [1, 32]");
    if (e.noise_sigma < 0 || e.exposure_s < 0 || e.chips < 0)
      er.Fail("noise_sigma", "noise, exposure and chips must be >= 0");
    if (!OneOf(e.tool_head, {"none", "drill", "saw", "auto"}))
      er.Fail("tool_head", "must be none, drill, saw or auto");
    r.Merge(er.Finish());
  }
  KERF_RETURN_IF_ERROR(r.Finish());
  KERF_RETURN_IF_ERROR(CheckScene(s, source));
  *scene = std::move(s);
  return Status::Ok();
}

Status ReadScene(const std::string& path, Scene* scene) {
  std::ifstream in(path);
  if (!in) return Status::Error(path + ": cannot open scene file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseScene(ss.str(), path, scene);
}

std::string SceneToJson(const Scene& s) {
  auto vec3 = [](const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); };
  json j;
  j["name"] = s.name;
  j["seed"] = s.seed;
  j["background"] = s.background;
  json joints = json::array();
  for (const JointSpec& jt : s.joints) {
    joints.push_back({{"type", jt.type},
                      {"x", jt.x},
                      {"length", jt.length},
                      {"depth", jt.depth},
                      {"face", jt.face},
                      {"end", jt.end},
                      {"angle_deg", jt.angle_deg},
                      {"centre", vec3(jt.centre)},
                      {"size", vec3(jt.size)},
                      {"rotation_deg", vec3(jt.rotation_deg)},
                      {"from_frame", jt.from_frame}});
  }
  j["beam"] = {{"size", vec3(s.beam_size)}, {"joints", joints}};
  j["tags"] = {{"family", s.tags.family},
               {"size", s.tags.size},
               {"pitch", s.tags.pitch},
               {"layout", s.tags.layout},
               {"density", s.tags.density},
               {"faces", s.tags.faces},
               {"first_id", s.tags.first_id},
               {"curvature", s.tags.curvature},
               {"end_margin", s.tags.end_margin},
               {"x_ranges", s.tags.x_ranges},
               {"joint_faces", s.tags.joint_faces}};
  json damage = json::array();
  for (const TagDamageSpec& d : s.damage) {
    damage.push_back({{"ids", d.ids}, {"from_frame", d.from_frame}, {"kind", d.kind}});
  }
  j["damage"] = damage;
  const Camera& c = s.camera;
  j["camera"] = {{"model", ToString(c.model)},
                 {"width", c.width},
                 {"height", c.height},
                 {"fx", c.fx()},
                 {"fy", c.fy()},
                 {"cx", c.cx()},
                 {"cy", c.cy()},
                 {"distortion", std::vector<double>(c.params.begin() + 4,
                                                    c.params.begin() + 4 + c.num_distortion)}};
  const TrajectorySpec& t = s.trajectory;
  j["trajectory"] = {{"type", t.type},
                     {"frames", t.frames},
                     {"fps", t.fps},
                     {"start_time", t.start_time},
                     {"distance_min", t.distance_min},
                     {"distance_max", t.distance_max},
                     {"orbit_min_deg", t.orbit_min_deg},
                     {"orbit_max_deg", t.orbit_max_deg},
                     {"passes", t.passes},
                     {"sweep_reach", t.sweep_reach},
                     {"shake", t.shake},
                     {"face", t.face},
                     {"x", t.x},
                     {"distance_start", t.distance_start},
                     {"distance_end", t.distance_end},
                     {"tilt_deg", t.tilt_deg},
                     {"vibration", t.vibration},
                     {"vibration_scale", t.vibration_scale}};
  const EffectsSpec& e = s.effects;
  json moves = json::array();
  for (const BeamMoveSpec& m : e.beam_moves) {
    moves.push_back({{"frame", m.frame},
                     {"translation", vec3(m.translation)},
                     {"rotation_deg", vec3(m.rotation_deg)}});
  }
  j["effects"] = {{"supersampling", e.supersampling},
                  {"noise_sigma", e.noise_sigma},
                  {"exposure_s", e.exposure_s},
                  {"blur_samples", e.blur_samples},
                  {"vignetting", e.vignetting},
                  {"exposure_variation", e.exposure_variation},
                  {"tool_head", e.tool_head},
                  {"chips", e.chips},
                  {"rolling_shutter_line_s", e.rolling_shutter_line_s},
                  {"beam_moves", moves}};
  return j.dump(2) + "\n";
}

std::vector<std::string> BuiltinSceneNames() {
  return {"workshop-mapping",
          "workshop-mapping-fisheye",
          "ring-mapping",
          "joints-mapping",
          "apriltag-mapping",
          "drill",
          "saw",
          "saber-saw",
          "moved-beam",
          "workshop-joint-mapping",
          "workshop-joint-drill",
          "workshop-joint-saw"};
}

Status BuiltinScene(const std::string& name, Scene* scene) {
  Scene s;
  s.name = name;
  s.camera = DefaultPinholeCamera();
  if (name == "workshop-mapping") {
    s.tags.density = "high";
  } else if (name == "workshop-mapping-fisheye") {
    s.camera = DefaultFisheyeCamera();
  } else if (name == "ring-mapping") {
    s.tags.layout = "ring";
    s.tags.faces = {"top", "+y", "-y", "bottom"};
  } else if (name == "joints-mapping") {
    s.joints = {JointSpec{}, JointSpec{}};
    s.joints[0].type = "cross-lap";
    s.joints[0].x = -0.15;
    s.joints[1].type = "half-lap";
    s.joints[1].end = "+x";
    s.joints[1].length = 0.16;
  } else if (name == "sparse-3m-mapping") {
    // The paper's Fig. 7 case: a long beam with tags only near its ends.
    s.beam_size = Eigen::Vector3d(3.0, 0.14, 0.14);
    s.tags.x_ranges = {{-1.5, -1.2}, {1.2, 1.5}};
    s.tags.density = "high";
    s.trajectory.frames = 600;
    s.trajectory.passes = 2;
  } else if (name == "apriltag-mapping") {
    s.tags.family = "apriltag-36h11";
  } else if (name == "drill" || name == "saw" || name == "saber-saw" || name == "moved-beam") {
    s.camera = DefaultFisheyeCamera();
    s.trajectory.type = "fabrication";
    s.trajectory.frames = 240;
    s.trajectory.vibration = name == "drill" ? "drill"
                             : name == "saw" ? "circular-saw"
                                             : "saber-saw";
    s.effects.exposure_s = 0.004;
    s.effects.chips = name == "drill" ? 12 : 25;
    s.effects.exposure_variation = 0.08;
    s.tags.density = "high";
    if (name == "saw") {
      s.joints = {JointSpec{}};
      s.joints[0].type = "cross-lap";
      s.joints[0].x = 0.2;
      s.joints[0].length = 0.03;
      s.joints[0].depth = 0.04;
      s.joints[0].from_frame = 120;
    }
    if (name == "moved-beam") {
      s.trajectory.vibration = "drill";
      s.effects.beam_moves = {BeamMoveSpec{}};
      s.effects.beam_moves[0].frame = 120;
      s.effects.beam_moves[0].translation = Eigen::Vector3d(0.05, -0.02, 0.0);
      s.effects.beam_moves[0].rotation_deg = Eigen::Vector3d(0, 0, 8);
    }
  } else if (name == "workshop-joint-mapping" || name == "workshop-joint-drill" ||
             name == "workshop-joint-saw") {
    // One jointed beam for the demo: mapped (all four long faces and the
    // joint faces tagged, a full orbit so the bottom and every joint face are
    // seen), then drilled and sawn against that map. The three scenes share
    // beam, joints and tags exactly (same ids at the same places).
    s.joints = {JointSpec{}, JointSpec{}};
    s.joints[0].type = "cross-lap";
    s.joints[0].x = -0.15;
    s.joints[1].type = "half-lap";
    s.joints[1].end = "+x";
    s.joints[1].length = 0.16;
    s.tags.faces = {"top", "bottom", "+y", "-y"};
    s.tags.joint_faces = true;
    s.tags.end_margin = 0.0;  // 40 tiles end to end: the untagged ends close within 2.5 mm
    if (name == "workshop-joint-mapping") {
      s.trajectory.frames = 360;
      s.trajectory.orbit_min_deg = -180;
      s.trajectory.orbit_max_deg = 180;
      s.trajectory.passes = 4;
      s.trajectory.sweep_reach = 0.6;  // past the +x end: the half-lap wall faces it
    } else {
      const bool drill = name == "workshop-joint-drill";
      s.camera = DefaultFisheyeCamera();
      s.trajectory.type = "fabrication";
      s.trajectory.frames = 240;
      s.trajectory.vibration = drill ? "drill" : "circular-saw";
      s.trajectory.x = drill ? 0.2 : 0.0;
      s.effects.exposure_s = 0.004;
      s.effects.chips = drill ? 12 : 25;
      s.effects.exposure_variation = 0.08;
    }
  } else {
    std::string names;
    for (const std::string& n : BuiltinSceneNames()) names += " " + n;
    return Status::Error("unknown built-in scene '" + name + "'; known:" + names);
  }
  *scene = std::move(s);
  return Status::Ok();
}

}  // namespace kerf::synth
