#include "tools/synth/scene_renderer.h"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <random>

#include "server/markers/marker_texture.h"
#include "tools/synth/joint_cuts.h"
#include "tools/synth/scene_check.h"

namespace kerf::synth {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr float kPaper = 0.86f;     // albedo of the white sticker
constexpr float kInk = 0.04f;       // albedo of the printed black
constexpr double kFloorZ = -0.75;   // the beam rests on trestles 0.75 m above the floor
constexpr double kFloorHalf = 4.0;  // the floor texture covers 8 m x 8 m

Rigid3d RotationAndTranslation(const Eigen::Vector3d& rotation_deg, const Eigen::Vector3d& t) {
  Rigid3d T = Rigid3d::Identity();
  T.linear() = RotationFromAngleAxis(rotation_deg * kDeg);
  T.translation() = t;
  return T;
}

// Anti-aliased coverage of polygons drawn at 4x and area-reduced.
cv::Mat PolygonCoverage(int width, int height,
                        const std::vector<std::vector<cv::Point2d>>& polygons) {
  const int k = 4;
  cv::Mat big(height * k, width * k, CV_8UC1, cv::Scalar(0));
  for (const auto& poly : polygons) {
    std::vector<cv::Point> pts;
    for (const cv::Point2d& p : poly)
      pts.emplace_back(static_cast<int>(std::lround((p.x + 0.5) * k)),
                       static_cast<int>(std::lround((p.y + 0.5) * k)));
    cv::fillPoly(big, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(255));
  }
  cv::Mat small, out;
  cv::resize(big, small, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  small.convertTo(out, CV_32FC1, 1.0 / 255);
  return out;
}

}  // namespace

Status SceneRenderer::SharedCameraRays(const Camera& camera,
                                       std::shared_ptr<const CameraRays>* out) {
  // Unprojecting every pixel corner is the slowest part of Init (iterative
  // undistortion); tests render many scenes with the same camera.
  static std::mutex mutex;
  static std::vector<std::shared_ptr<const CameraRays>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  for (const auto& entry : cache) {
    if (entry->camera.model == camera.model && entry->camera.width == camera.width &&
        entry->camera.height == camera.height && entry->camera.params == camera.params) {
      *out = entry;
      return Status::Ok();
    }
  }
  auto rays = std::make_shared<CameraRays>();
  rays->camera = camera;
  KERF_RETURN_IF_ERROR(rays->rays.Build(camera));
  const int w = camera.width, h = camera.height;
  rays->pixel_angle.assign(static_cast<size_t>(w) * h, 0.0f);
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      if (!rays->rays.PixelValid(c, r)) continue;
      const Eigen::Vector3d a = rays->rays.Corner(c, r).normalized();
      const double da = (rays->rays.Corner(c + 1, r).normalized() - a).norm();
      const double db = (rays->rays.Corner(c, r + 1).normalized() - a).norm();
      rays->pixel_angle[r * w + c] = static_cast<float>(std::max(da, db));
    }
  }
  if (cache.size() >= 4) cache.erase(cache.begin());
  cache.push_back(rays);
  *out = rays;
  return Status::Ok();
}

Status SceneRenderer::Init(const Scene& scene) {
  // Every rendering starts here (kerf synth, synthetic: sources, tests), so
  // scenes built in code or changed after parsing are bounded too.
  KERF_RETURN_IF_ERROR(CheckScene(scene, "scene '" + scene.name + "'"));
  scene_ = scene;
  std::string error;
  if (!scene_.camera.IsValid(&error)) return Status::Error("scene camera: " + error);
  trajectory_ = std::make_unique<Trajectory>(scene_);
  KERF_RETURN_IF_ERROR(SharedCameraRays(scene_.camera, &camera_rays_));
  rays_ = &camera_rays_->rays;
  pixel_angle_ = camera_rays_->pixel_angle.data();
  const int w = rays_->width(), h = rays_->height();
  KERF_RETURN_IF_ERROR(SceneSolid(scene_, &solid_));
  KERF_RETURN_IF_ERROR(LayoutTags(scene_, &tags_));
  tag_render_.clear();
  tag_render_.resize(tags_.size());
  std::mt19937_64 rng(scene_.seed * 104729 + 3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (size_t i = 0; i < tags_.size(); ++i) {
    TagRender& tr = tag_render_[i];
    tr.R_marker_beam = tags_[i].T_beam_marker.rotation().transpose();
    tr.t_marker_beam = -tr.R_marker_beam * tags_[i].T_beam_marker.translation();
    const double s = tags_[i].size;
    tr.scratch_point = Eigen::Vector2d(0.3 * s * u(rng), 0.3 * s * u(rng));
    const double angle = M_PI * u(rng);
    tr.scratch_dir = Eigen::Vector2d(std::cos(angle), std::sin(angle));
    tr.scratch_half_width = 0.12 * s;
  }
  // Face grids for tag lookups.
  const Eigen::Vector3d half = scene_.beam_size / 2;
  for (int face = 2; face < 6; ++face) {
    Eigen::Vector3d n, a, b;
    FaceAxes(face, &n, &a, &b);
    FaceGrid& g = face_grid_[face];
    g.cell = 0.025;
    g.a0 = -half.x() - g.cell;
    g.b0 = -std::abs(b.dot(half)) - g.cell;
    g.na = static_cast<int>(std::ceil(2 * (half.x() + g.cell) / g.cell)) + 1;
    g.nb = static_cast<int>(std::ceil(2 * (std::abs(b.dot(half)) + g.cell) / g.cell)) + 1;
    g.cells.assign(static_cast<size_t>(g.na) * g.nb, {});
  }
  joint_face_tags_.clear();
  for (size_t i = 0; i < tags_.size(); ++i) {
    const PlacedTag& t = tags_[i];
    if (t.face >= kNumBoxFaces) {  // a joint face: few tags, a plain list
      joint_face_tags_[t.face].push_back(static_cast<int>(i));
      continue;
    }
    Eigen::Vector3d n, a, b;
    FaceAxes(t.face, &n, &a, &b);
    FaceGrid& g = face_grid_[t.face];
    double amin = 1e9, amax = -1e9, bmin = 1e9, bmax = -1e9;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d p =
          t.T_beam_marker * Eigen::Vector3d((k & 1 ? 0.5 : -0.5) * t.paper_along,
                                            (k & 2 ? 0.5 : -0.5) * t.paper_across, 0);
      amin = std::min(amin, p.dot(a));
      amax = std::max(amax, p.dot(a));
      bmin = std::min(bmin, p.dot(b));
      bmax = std::max(bmax, p.dot(b));
    }
    const int ia0 = std::max(0, static_cast<int>((amin - g.a0) / g.cell));
    const int ia1 = std::min(g.na - 1, static_cast<int>((amax - g.a0) / g.cell));
    const int ib0 = std::max(0, static_cast<int>((bmin - g.b0) / g.cell));
    const int ib1 = std::min(g.nb - 1, static_cast<int>((bmax - g.b0) / g.cell));
    for (int ia = ia0; ia <= ia1; ++ia) {
      for (int ib = ib0; ib <= ib1; ++ib) g.cells[ib * g.na + ia].push_back(static_cast<int>(i));
    }
  }
  wood_ = WoodTexture(scene_.beam_size, scene_.seed);
  if (scene_.background == "workshop") {
    floor_ = MipTexture(MakeFloorTexture(scene_.seed));
    walls_ = MipTexture(MakeWallPanorama(scene_.seed));
  }
  // Vignetting: smooth radial fall-off to (1 - vignetting) at the corners.
  vignette_.create(h, w, CV_32FC1);
  const double half_diag2 = (w * w + h * h) / 4.0;
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      const double dx = c - (w - 1) / 2.0, dy = r - (h - 1) / 2.0;
      vignette_.at<float>(r, c) =
          static_cast<float>(1.0 - scene_.effects.vignetting * (dx * dx + dy * dy) / half_diag2);
    }
  }
  // Tool head fixed in the image.
  std::string tool = scene_.effects.tool_head;
  if (tool == "auto") {
    tool = "none";
    if (scene_.trajectory.type == "fabrication") {
      tool = scene_.trajectory.vibration == "drill"  ? "drill"
             : scene_.trajectory.vibration == "none" ? "none"
                                                     : "saw";
    }
  }
  tool_alpha_.release();
  tool_value_.release();
  if (tool == "drill") {
    // A drill bit rising from the bottom edge towards the image centre.
    const double cx = w * 0.5;
    tool_alpha_ = PolygonCoverage(w, h,
                                  {{{cx - 0.028 * w, h + 1.0},
                                    {cx + 0.028 * w, h + 1.0},
                                    {cx + 0.016 * w, h * 0.62},
                                    {cx, h * 0.57},
                                    {cx - 0.016 * w, h * 0.62}}});
    tool_value_.create(h, w, CV_32FC1);
    for (int r = 0; r < h; ++r) {
      for (int c = 0; c < w; ++c) {
        const double across = (c - cx) / (0.028 * w);
        tool_value_.at<float>(r, c) = static_cast<float>(
            0.32 + 0.18 * std::sin(0.09 * r + 2.5 * across) + 0.15 * (1 - across * across));
      }
    }
  } else if (tool == "saw") {
    // The blade guard in the lower left and the blade's edge.
    tool_alpha_ = PolygonCoverage(
        w, h,
        {{{-1.0, h * 0.70}, {w * 0.28, h * 0.78}, {w * 0.40, h + 1.0}, {-1.0, h + 1.0}},
         {{w * 0.40, h + 1.0}, {w * 0.41, h + 1.0}, {w * 0.352, h * 0.60}, {w * 0.345, h * 0.60}}});
    tool_value_.create(h, w, CV_32FC1);
    for (int r = 0; r < h; ++r) {
      for (int c = 0; c < w; ++c)
        tool_value_.at<float>(r, c) =
            static_cast<float>(0.12 + 0.08 * r / h + 0.03 * std::sin(0.05 * c));
    }
  }
  beam_moves_.clear();
  for (const BeamMoveSpec& m : scene_.effects.beam_moves)
    beam_moves_.push_back(RotationAndTranslation(m.rotation_deg, m.translation));
  value_.create(h, w, CV_32FC1);
  surface_.assign(static_cast<size_t>(w) * h, 0);
  return Status::Ok();
}

double SceneRenderer::Timestamp(int index) const {
  return scene_.trajectory.start_time + index / scene_.trajectory.fps;
}

Rigid3d SceneRenderer::WorldFromBeam(int index) const {
  Rigid3d T = Rigid3d::Identity();
  for (size_t i = 0; i < beam_moves_.size(); ++i) {
    if (scene_.effects.beam_moves[i].frame <= index) T = beam_moves_[i];
  }
  return T;
}

void SceneRenderer::EnsureTexture(int tag_index) const {
  TagRender& tr = tag_render_[tag_index];
  if (tr.texture) return;
  // Close-up tool cameras need finer textures; 128 px keeps every edge on
  // an even texel boundary up to mip level 4 (quiet zone 16 px).
  const int pps = scene_.trajectory.type == "fabrication" ? 256 : 128;
  MarkerTexture tex;
  if (RenderMarkerTexture(scene_.tags.family, tags_[tag_index].id, pps, &tex).ok()) {
    tr.texture = std::make_unique<MipTexture>(tex.gray8);
    tr.square = tex.size_square;
  } else {
    // Ids were validated by LayoutTags; a failure here leaves blank paper.
    tr.texture = std::make_unique<MipTexture>(cv::Mat(8, 8, CV_8UC1, cv::Scalar(255)));
    tr.square = cv::Rect2d(0, 0, 8, 8);
  }
}

float SceneRenderer::TagAlbedo(int tag_index, const Eigen::Vector3d& p_beam, double footprint_m,
                               int frame, bool* on_paper) const {
  const PlacedTag& tag = tags_[tag_index];
  *on_paper = false;
  if (tag.removed_from_frame >= 0 && frame >= tag.removed_from_frame) return 0.0f;
  const TagRender& tr = tag_render_[tag_index];
  const Eigen::Vector3d q = tr.R_marker_beam * p_beam + tr.t_marker_beam;
  if (std::abs(q.x()) > tag.paper_along / 2 || std::abs(q.y()) > tag.paper_across / 2) return 0.0f;
  *on_paper = true;
  if (tag.scratched_from_frame >= 0 && frame >= tag.scratched_from_frame) {
    const Eigen::Vector2d m(q.x(), q.y());
    const Eigen::Vector2d off = m - tr.scratch_point;
    const double dist = std::abs(off.x() * tr.scratch_dir.y() - off.y() * tr.scratch_dir.x());
    if (dist < tr.scratch_half_width) return 0.9f * wood_.Albedo(p_beam);
  }
  EnsureTexture(tag_index);
  const double texel_m = tag.size / tr.square.width;
  const double u = tr.square.x + (q.x() / tag.size + 0.5) * tr.square.width;
  const double v = tr.square.y + (0.5 - q.y() / tag.size) * tr.square.height;
  float value = 1.0f;
  if (u >= 0 && v >= 0 && u < tr.texture->width() && v < tr.texture->height()) {
    value = tr.texture->Sample(u, v, tr.texture->LevelFor(footprint_m / texel_m));
  }
  return kInk + (kPaper - kInk) * value;
}

float SceneRenderer::Background(const PoseContext& ctx, const Eigen::Vector3d& d_beam,
                                double footprint_rad) const {
  if (floor_.empty()) return 0.45f;
  const Eigen::Vector3d d = ctx.R_world_beam * d_beam;
  const Eigen::Vector3d o = ctx.R_world_beam * ctx.origin_beam + ctx.t_world_beam;
  const double dn = d.norm();
  if (d.z() < 0) {
    const double t = (kFloorZ - o.z()) / d.z();
    const Eigen::Vector3d p = o + t * d;
    if (std::abs(p.x()) < kFloorHalf && std::abs(p.y()) < kFloorHalf) {
      const double texels_per_m = floor_.width() / (2 * kFloorHalf);
      const double cosi = std::max(0.1, -d.z() / dn);
      const double footprint = t * dn * footprint_rad / cosi * texels_per_m;
      const double u = (p.x() + kFloorHalf) * texels_per_m, v = (p.y() + kFloorHalf) * texels_per_m;
      return 0.8f * floor_.Sample(u, v, floor_.LevelFor(footprint));
    }
  }
  const double az = std::atan2(d.y(), d.x());
  const double el = std::atan2(d.z(), std::sqrt(d.x() * d.x() + d.y() * d.y()));
  const double u = (az / (2 * M_PI) + 0.5) * walls_.width();
  const double v = (0.5 - el / M_PI) * walls_.height();
  return 0.7f * walls_.Sample(u, v, walls_.LevelFor(footprint_rad * walls_.width() / (2 * M_PI)));
}

float SceneRenderer::Shade(const PoseContext& ctx, const Eigen::Vector3d& ray_camera,
                           double footprint_rad, uint32_t* surface) const {
  const Eigen::Vector3d d = ctx.R_beam_camera * ray_camera;
  SolidHit hit;
  if (!solid_.Intersect(ctx.origin_beam, d, ctx.frame, &hit)) {
    *surface = 0;
    return Background(ctx, d, footprint_rad);
  }
  const Eigen::Vector3d p = ctx.origin_beam + hit.t * d;
  const double dn = d.norm();
  const double cosi = std::max(0.15, std::abs(hit.normal.dot(d)) / dn);
  const double footprint_m = hit.t * dn * footprint_rad / cosi;
  float albedo = -1.0f;
  uint32_t id = static_cast<uint32_t>(hit.face + 1);
  if (hit.face >= 2 && hit.face < kNumBoxFaces) {
    const FaceGrid& g = face_grid_[hit.face];
    Eigen::Vector3d n, a, b;
    FaceAxes(hit.face, &n, &a, &b);
    const int ia = static_cast<int>((p.dot(a) - g.a0) / g.cell);
    const int ib = static_cast<int>((p.dot(b) - g.b0) / g.cell);
    if (ia >= 0 && ib >= 0 && ia < g.na && ib < g.nb) {
      for (int tag_index : g.cells[ib * g.na + ia]) {
        bool on_paper = false;
        const float v = TagAlbedo(tag_index, p, footprint_m, ctx.frame, &on_paper);
        if (on_paper) {
          albedo = v;
          id |= static_cast<uint32_t>(tag_index + 1) << 8;
          break;
        }
      }
    }
  } else if (hit.face >= kNumBoxFaces) {
    const auto it = joint_face_tags_.find(hit.face);
    for (size_t k = 0; it != joint_face_tags_.end() && k < it->second.size(); ++k) {
      bool on_paper = false;
      const float v = TagAlbedo(it->second[k], p, footprint_m, ctx.frame, &on_paper);
      if (on_paper) {
        albedo = v;
        id |= static_cast<uint32_t>(it->second[k] + 1) << 8;
        break;
      }
    }
  }
  if (albedo < 0) albedo = wood_.Albedo(p);
  *surface = id;
  const Eigen::Vector3d n_world = ctx.R_world_beam * hit.normal;
  const double diffuse = std::max(0.0, n_world.dot(light_world_));
  // Ambient plus a key light; the camera-facing term keeps shadowed faces
  // readable as in a lit workshop.
  const double shading = 0.35 + 0.5 * diffuse + 0.25 * cosi;
  return static_cast<float>(albedo * shading);
}

SceneRenderer::PoseContext SceneRenderer::Context(const Rigid3d& T_beam_camera, int frame) const {
  PoseContext ctx;
  ctx.R_beam_camera = T_beam_camera.rotation();
  ctx.origin_beam = T_beam_camera.translation();
  const Rigid3d T_world_beam = WorldFromBeam(frame);
  ctx.R_world_beam = T_world_beam.rotation();
  ctx.t_world_beam = T_world_beam.translation();
  ctx.frame = frame;
  return ctx;
}

void SceneRenderer::RenderPass(int frame, double t_mid, cv::Mat* accum) {
  const int w = rays_->width(), h = rays_->height();
  const double line_s = scene_.effects.rolling_shutter_line_s;
  std::vector<PoseContext> rows(line_s > 0 ? h : 1);
  for (size_t r = 0; r < rows.size(); ++r) {
    const double t = t_mid + (line_s > 0 ? (r - (h - 1) / 2.0) * line_s : 0.0);
    rows[r] = Context(trajectory_->PoseAt(t), frame);
  }
  for (int r = 0; r < h; ++r) {
    const PoseContext& ctx = rows[line_s > 0 ? r : 0];
    float* out = value_.ptr<float>(r);
    for (int c = 0; c < w; ++c) {
      if (!rays_->PixelValid(c, r)) {
        out[c] = 0.0f;
        surface_[r * w + c] = 0xFFFFFFFF;
        continue;
      }
      out[c] =
          Shade(ctx, rays_->Ray(c, r, 0.5, 0.5), pixel_angle_[r * w + c], &surface_[r * w + c]);
    }
  }
  const int s = scene_.effects.supersampling;
  if (s > 1) {
    // Edge pixels: a neighbour on another surface, a step inside a sticker
    // (marker edges must be area-sampled for exact corners), or a strong step
    // elsewhere (wood grain and floor texture do not need it).
    std::vector<uint8_t> edge(static_cast<size_t>(w) * h, 0);
    const float tag_threshold = 0.015f, other_threshold = 0.12f;
    auto differs = [&](size_t i, size_t j, float vi, float vj) {
      if (surface_[i] != surface_[j]) return true;
      const float step = std::abs(vi - vj);
      return step > ((surface_[i] >> 8) ? tag_threshold : other_threshold);
    };
    for (int r = 0; r < h; ++r) {
      const float* v0 = value_.ptr<float>(r);
      const float* v1 = r + 1 < h ? value_.ptr<float>(r + 1) : nullptr;
      for (int c = 0; c < w; ++c) {
        const size_t i = static_cast<size_t>(r) * w + c;
        if (c + 1 < w && differs(i, i + 1, v0[c], v0[c + 1])) edge[i] = edge[i + 1] = 1;
        if (v1 && differs(i, i + w, v0[c], v1[c])) edge[i] = edge[i + w] = 1;
      }
    }
    for (int r = 0; r < h; ++r) {
      const PoseContext& ctx = rows[line_s > 0 ? r : 0];
      float* out = value_.ptr<float>(r);
      for (int c = 0; c < w; ++c) {
        const size_t i = static_cast<size_t>(r) * w + c;
        if (!edge[i] || !rays_->PixelValid(c, r)) continue;
        const double footprint = pixel_angle_[i] / s;
        double sum = 0.0;
        uint32_t surface;
        for (int sy = 0; sy < s; ++sy) {
          for (int sx = 0; sx < s; ++sx) {
            sum +=
                Shade(ctx, rays_->Ray(c, r, (sx + 0.5) / s, (sy + 0.5) / s), footprint, &surface);
          }
        }
        out[c] = static_cast<float>(sum / (s * s));
      }
    }
  }
  *accum += value_;
}

std::vector<SceneRenderer::Chip> SceneRenderer::ChipsOf(int frame) const {
  std::vector<Chip> chips;
  if (scene_.effects.chips <= 0) return chips;
  std::mt19937_64 rng(scene_.seed * 1000003 + static_cast<uint64_t>(frame) * 7 + 11);
  std::uniform_real_distribution<double> u(0, 1);
  const int w = rays_->width(), h = rays_->height();
  for (int i = 0; i < scene_.effects.chips; ++i) {
    Chip chip;
    chip.centre = Eigen::Vector2d(u(rng) * w, u(rng) * h);
    const double size = 2.0 + 12.0 * u(rng) * u(rng);
    chip.radius_x = size;
    chip.radius_y = size * (0.35 + 0.65 * u(rng));
    chip.angle = M_PI * u(rng);
    chip.value = 0.5 + 0.35 * u(rng);
    chips.push_back(chip);
  }
  return chips;
}

bool SceneRenderer::Occluded2d(const Eigen::Vector2d& px, const std::vector<Chip>& chips) const {
  if (!tool_alpha_.empty()) {
    const int c = static_cast<int>(std::lround(px.x())), r = static_cast<int>(std::lround(px.y()));
    if (c >= 0 && r >= 0 && c < tool_alpha_.cols && r < tool_alpha_.rows &&
        tool_alpha_.at<float>(r, c) > 0.5f)
      return true;
  }
  for (const Chip& chip : chips) {
    const Eigen::Vector2d d = px - chip.centre;
    const double ca = std::cos(chip.angle), sa = std::sin(chip.angle);
    const double x = (ca * d.x() + sa * d.y()) / chip.radius_x,
                 y = (-sa * d.x() + ca * d.y()) / chip.radius_y;
    if (x * x + y * y < 1.0) return true;
  }
  return false;
}

bool SceneRenderer::ProjectAtReadout(const Eigen::Vector3d& p_beam, double t_mid,
                                     Eigen::Vector2d* px, Rigid3d* T_used) const {
  Rigid3d T = trajectory_->PoseAt(t_mid);
  if (!scene_.camera.Project(T.inverse() * p_beam, px)) return false;
  const double line_s = scene_.effects.rolling_shutter_line_s;
  if (line_s > 0) {
    // The row that sees the point was read at another time: iterate to the
    // fixed point row -> pose -> projection (converges in a few steps).
    for (int it = 0; it < 4; ++it) {
      const double row = std::clamp(px->y(), 0.0, scene_.camera.height - 1.0);
      T = trajectory_->PoseAt(t_mid + (row - (scene_.camera.height - 1) / 2.0) * line_s);
      if (!scene_.camera.Project(T.inverse() * p_beam, px)) return false;
    }
  }
  if (T_used) *T_used = T;
  return true;
}

Status SceneRenderer::MakeGroundTruth(int index, const std::vector<Chip>& chips,
                                      FrameGroundTruth* gt) const {
  const double t_mid = index / scene_.trajectory.fps;
  gt->index = index;
  gt->timestamp = Timestamp(index);
  gt->T_beam_camera = trajectory_->PoseAt(t_mid);
  gt->T_world_beam = WorldFromBeam(index);
  gt->tags.clear();
  const Eigen::Vector3d eye = gt->T_beam_camera.translation();
  for (size_t i = 0; i < tags_.size(); ++i) {
    const PlacedTag& tag = tags_[i];
    if (tag.removed_from_frame >= 0 && index >= tag.removed_from_frame) continue;
    const Eigen::Vector3d n = tag.T_beam_marker.rotation().col(2);
    if ((eye - tag.T_beam_marker.translation()).dot(n) <= 0) continue;  // seen from behind
    TagGroundTruth t;
    t.id = tag.id;
    const auto corners = TagCorners(tag);
    bool projected = true, any_in = false, all_in = true;
    for (int k = 0; k < 4; ++k) {
      if (!ProjectAtReadout(corners[k], t_mid, &t.corners[k], nullptr)) {
        projected = false;
        break;
      }
      const bool in = scene_.camera.InImage(t.corners[k]);
      any_in = any_in || in;
      all_in = all_in && in;
    }
    if (!projected || !any_in) continue;
    t.corners_in_image = all_in;
    const TagRender& tr = tag_render_[i];
    const bool scratched = tag.scratched_from_frame >= 0 && index >= tag.scratched_from_frame;
    int visible = 0;
    constexpr int kGrid = 6;
    for (int gy = 0; gy < kGrid; ++gy) {
      for (int gx = 0; gx < kGrid; ++gx) {
        const Eigen::Vector2d m(((gx + 0.5) / kGrid - 0.5) * tag.size,
                                ((gy + 0.5) / kGrid - 0.5) * tag.size);
        if (scratched) {
          const Eigen::Vector2d off = m - tr.scratch_point;
          if (std::abs(off.x() * tr.scratch_dir.y() - off.y() * tr.scratch_dir.x()) <
              tr.scratch_half_width)
            continue;
        }
        const Eigen::Vector3d p = tag.T_beam_marker * Eigen::Vector3d(m.x(), m.y(), 0);
        if (!solid_.Contains(p - 1e-4 * n, index)) continue;  // cut away
        Eigen::Vector2d px;
        Rigid3d T_used;
        if (!ProjectAtReadout(p, t_mid, &px, &T_used) || !scene_.camera.InImage(px)) continue;
        SolidHit hit;
        const Eigen::Vector3d o = T_used.translation();
        if (solid_.Intersect(o, p - o, index, &hit) && hit.t < 1.0 - 1e-6)
          continue;  // the beam is in front
        if (Occluded2d(px, chips)) continue;
        ++visible;
      }
    }
    t.visible_fraction = static_cast<double>(visible) / (kGrid * kGrid);
    gt->tags.push_back(t);
  }
  return Status::Ok();
}

Status SceneRenderer::GroundTruth(int index, FrameGroundTruth* gt) {
  if (index < 0 || index >= num_frames())
    return Status::Error("frame " + std::to_string(index) + " out of range");
  return MakeGroundTruth(index, ChipsOf(index), gt);
}

Status SceneRenderer::Render(int index, RenderedFrame* out) {
  if (!trajectory_) return Status::Error("SceneRenderer::Render before Init");
  if (index < 0 || index >= num_frames()) {
    return Status::Error("frame " + std::to_string(index) + " out of range [0, " +
                         std::to_string(num_frames()) + ")");
  }
  const int w = rays_->width(), h = rays_->height();
  const double t_mid = index / scene_.trajectory.fps;
  cv::Mat accum(h, w, CV_32FC1, cv::Scalar(0));
  const EffectsSpec& fx = scene_.effects;
  const int passes = fx.exposure_s > 0 ? fx.blur_samples : 1;
  for (int k = 0; k < passes; ++k) {
    const double t = passes > 1 ? t_mid + ((k + 0.5) / passes - 0.5) * fx.exposure_s : t_mid;
    RenderPass(index, t, &accum);
  }
  accum /= passes;
  // Exposure: a slow gain drift, deterministic per seed.
  const double phase = static_cast<double>(scene_.seed % 1000) * 0.37;
  const double gain = 1.0 + fx.exposure_variation * std::sin(2 * M_PI * t_mid / 6.0 + phase);
  accum = accum.mul(vignette_, 255.0 * gain);
  if (!tool_alpha_.empty()) {
    cv::Mat tool = tool_value_ * 255.0;
    accum = accum.mul(1.0 - tool_alpha_) + tool.mul(tool_alpha_);
  }
  const std::vector<Chip> chips = ChipsOf(index);
  for (const Chip& chip : chips) {
    const double reach = std::max(chip.radius_x, chip.radius_y) + 1;
    const int c0 = std::max(0, static_cast<int>(chip.centre.x() - reach)),
              c1 = std::min(w - 1, static_cast<int>(chip.centre.x() + reach));
    const int r0 = std::max(0, static_cast<int>(chip.centre.y() - reach)),
              r1 = std::min(h - 1, static_cast<int>(chip.centre.y() + reach));
    const double ca = std::cos(chip.angle), sa = std::sin(chip.angle);
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        const double dx = c - chip.centre.x(), dy = r - chip.centre.y();
        const double x = (ca * dx + sa * dy) / chip.radius_x,
                     y = (-sa * dx + ca * dy) / chip.radius_y;
        const double e = std::sqrt(x * x + y * y);
        const double alpha = std::clamp((1.0 - e) * chip.radius_y + 0.5, 0.0, 1.0);
        if (alpha <= 0) continue;
        // Chips are lit wood: brighter in the middle.
        const double value = 255.0 * chip.value * (1.0 - 0.25 * e);
        float& v = accum.at<float>(r, c);
        v = static_cast<float>((1 - alpha) * v + alpha * value);
      }
    }
  }
  if (fx.noise_sigma > 0) {
    cv::Mat noise(h, w, CV_32FC1);
    cv::RNG rng(scene_.seed * 2654435761ULL + static_cast<uint64_t>(index) * 40503ULL + 1);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, fx.noise_sigma);
    accum += noise;
  }
  accum.convertTo(out->image, CV_8UC1);  // rounds and saturates
  return MakeGroundTruth(index, chips, &out->gt);
}

}  // namespace kerf::synth
