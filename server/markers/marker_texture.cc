#include "server/markers/marker_texture.h"

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagCircle49h12.h>
#include <apriltag/tagStandard41h12.h>
#include <apriltag/tagStandard52h13.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <map>
#include <mutex>
#include <opencv2/aruco.hpp>

#include "server/markers/stag_codebook.h"
#include "server/markers/stag_geometry.h"

namespace kerf {
namespace {

// ---- AprilTag families (libapriltag), created once per process ----

struct AprilTagFamilyInfo {
  const char* name;  // Kerf's name
  apriltag_family_t* (*create)();
};

constexpr AprilTagFamilyInfo kAprilTagFamilies[] = {
    {"apriltag-36h11", tag36h11_create},
    {"apriltag-standard41h12", tagStandard41h12_create},
    {"apriltag-standard52h13", tagStandard52h13_create},
    {"apriltag-circle49h12", tagCircle49h12_create},
};

// The families live for the whole process (libapriltag's tables are static
// data; creating them once avoids re-allocating per texture). The map is
// never destroyed: a static map's destructor would drop the only pointers to
// the families before the process ends (LeakSanitizer reported them as
// leaks), and a caller may still hold a family during static destruction.
apriltag_family_t* AprilTagFamily(const std::string& family) {
  static std::mutex mutex;
  static auto* const families = new std::map<std::string, apriltag_family_t*>;
  std::lock_guard<std::mutex> lock(mutex);
  if (auto it = families->find(family); it != families->end()) return it->second;
  for (const AprilTagFamilyInfo& info : kAprilTagFamilies) {
    if (family == info.name) return (*families)[family] = info.create();
  }
  return nullptr;
}

// ---- ArUco dictionaries (OpenCV) ----

struct ArucoDictInfo {
  const char* name;  // after "aruco-"
  cv::aruco::PREDEFINED_DICTIONARY_NAME dict;
};

constexpr ArucoDictInfo kArucoDicts[] = {
    {"4x4_50", cv::aruco::DICT_4X4_50},
    {"4x4_100", cv::aruco::DICT_4X4_100},
    {"4x4_250", cv::aruco::DICT_4X4_250},
    {"4x4_1000", cv::aruco::DICT_4X4_1000},
    {"5x5_50", cv::aruco::DICT_5X5_50},
    {"5x5_100", cv::aruco::DICT_5X5_100},
    {"5x5_250", cv::aruco::DICT_5X5_250},
    {"5x5_1000", cv::aruco::DICT_5X5_1000},
    {"6x6_50", cv::aruco::DICT_6X6_50},
    {"6x6_100", cv::aruco::DICT_6X6_100},
    {"6x6_250", cv::aruco::DICT_6X6_250},
    {"6x6_1000", cv::aruco::DICT_6X6_1000},
    {"7x7_50", cv::aruco::DICT_7X7_50},
    {"7x7_100", cv::aruco::DICT_7X7_100},
    {"7x7_250", cv::aruco::DICT_7X7_250},
    {"7x7_1000", cv::aruco::DICT_7X7_1000},
    {"original", cv::aruco::DICT_ARUCO_ORIGINAL},
    {"apriltag_16h5", cv::aruco::DICT_APRILTAG_16h5},
    {"apriltag_25h9", cv::aruco::DICT_APRILTAG_25h9},
    {"apriltag_36h10", cv::aruco::DICT_APRILTAG_36h10},
    {"apriltag_36h11", cv::aruco::DICT_APRILTAG_36h11},
};

cv::Ptr<cv::aruco::Dictionary> ArucoDictionary(const std::string& family) {
  const std::string prefix = "aruco-";
  if (family.rfind(prefix, 0) != 0) return nullptr;
  const std::string name = family.substr(prefix.size());
  for (const ArucoDictInfo& info : kArucoDicts) {
    if (name == info.name) return cv::aruco::getPredefinedDictionary(info.dict);
  }
  return nullptr;
}

// Kerf's quiet zone around ArUco markers, in units of the marker side.
constexpr double kArucoQuietZone = 0.125;

Status UnknownFamily(const std::string& family) {
  std::string names;
  for (const std::string& name : MarkerTextureFamilies()) names += " " + name;
  return Status::Error("unknown marker family '" + family + "'; supported:" + names);
}

// ---- Area-sampled drawing of a cell grid (AprilTag, ArUco) ----

// `cells`: CV_8UC1, one pixel per cell (0 black, 255 white). The size square
// spans cells [square_offset, square_offset + square_cells] in both axes;
// `extra_margin_cells` of white paper are added around the grid.
void DrawCellGrid(const cv::Mat& cells, int square_offset, int square_cells,
                  double extra_margin_cells, int pixels_per_square_side, MarkerTexture* out) {
  const double cell_px = static_cast<double>(pixels_per_square_side) / square_cells;
  const int margin_px =
      static_cast<int>(std::ceil((square_offset + extra_margin_cells) * cell_px - 1e-9));
  const int side = pixels_per_square_side + 2 * margin_px;
  const double grid_origin = margin_px - square_offset * cell_px;  // texture px of cell 0's edge
  const int n = cells.cols;

  // Per texture column (and, by symmetry, row): the cells it overlaps and the
  // overlap lengths in pixels. The exact area average of a pixel is then the
  // separable sum over these weights; area outside the grid is white.
  struct Overlap {
    int first_cell = 0;
    std::vector<double> weights;
  };
  std::vector<Overlap> overlaps(side);
  for (int c = 0; c < side; ++c) {
    const double u0 = (c - grid_origin) / cell_px;
    const double u1 = (c + 1 - grid_origin) / cell_px;
    const int first = std::max(0, static_cast<int>(std::floor(u0)));
    const int last = std::min(n - 1, static_cast<int>(std::ceil(u1)) - 1);
    overlaps[c].first_cell = first;
    for (int k = first; k <= last; ++k) {
      const double overlap = std::min(u1, k + 1.0) - std::max(u0, static_cast<double>(k));
      overlaps[c].weights.push_back(std::max(0.0, overlap) * cell_px);  // pixels of this column
    }
  }
  out->gray8.create(side, side, CV_8UC1);
  for (int r = 0; r < side; ++r) {
    const Overlap& oy = overlaps[r];
    uint8_t* row = out->gray8.ptr<uint8_t>(r);
    for (int c = 0; c < side; ++c) {
      const Overlap& ox = overlaps[c];
      double inside = 0.0;
      double value = 0.0;
      for (size_t j = 0; j < oy.weights.size(); ++j) {
        const uint8_t* cell_row = cells.ptr<uint8_t>(oy.first_cell + static_cast<int>(j));
        for (size_t i = 0; i < ox.weights.size(); ++i) {
          const double w = oy.weights[j] * ox.weights[i];
          inside += w;
          value += w * cell_row[ox.first_cell + static_cast<int>(i)];
        }
      }
      value += (1.0 - inside) * 255.0;
      row[c] = static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L));
    }
  }
  out->size_square =
      cv::Rect2d(margin_px, margin_px, pixels_per_square_side, pixels_per_square_side);
}

Status RenderAprilTag(const std::string& family, apriltag_family_t* fam, int id, int pps,
                      MarkerTexture* out) {
  if (id < 0 || id >= static_cast<int>(fam->ncodes)) {
    return Status::Error("marker " + family + " id " + std::to_string(id) + " out of range [0, " +
                         std::to_string(fam->ncodes) + ")");
  }
  image_u8_t* image = apriltag_to_image(fam, id);
  if (image == nullptr)
    return Status::Error("libapriltag could not draw " + family + " id " + std::to_string(id));
  cv::Mat cells(image->height, image->width, CV_8UC1);
  for (int r = 0; r < image->height; ++r) {
    for (int c = 0; c < image->width; ++c)
      cells.at<uint8_t>(r, c) = image->buf[r * image->stride + c];
  }
  // Debian's libapriltag does not export image_u8_destroy; the image is two
  // calloc'ed blocks (apriltag's common/image_u8.c), freed the same way.
  std::free(image->buf);
  std::free(image);
  const int offset = (fam->total_width - fam->width_at_border) / 2;
  // One extra white cell beyond the grid: the outer ring of the standard and
  // circle families carries data bits, which need paper around them too.
  DrawCellGrid(cells, offset, fam->width_at_border, 1.0, pps, out);
  return Status::Ok();
}

Status RenderAruco(const std::string& family, const cv::Ptr<cv::aruco::Dictionary>& dict, int id,
                   int pps, MarkerTexture* out) {
  if (id < 0 || id >= dict->bytesList.rows) {
    return Status::Error("marker " + family + " id " + std::to_string(id) + " out of range [0, " +
                         std::to_string(dict->bytesList.rows) + ")");
  }
  const int cells_side = dict->markerSize + 2;  // data bits + one black border bit each side
  cv::Mat cells;
  dict->drawMarker(id, cells_side, cells, 1);  // exactly one pixel per cell
  DrawCellGrid(cells, 0, cells_side, kArucoQuietZone * cells_side, pps, out);
  return Status::Ok();
}

// ---- STag, drawn from its geometry ----

struct Disc {
  double x, y, r;
};

Status RenderStag(const std::string& family, int hd, int id, int pps, MarkerTexture* out) {
  const StagCodebook* codebook = nullptr;
  KERF_RETURN_IF_ERROR(GetDefaultStagCodebook(hd, &codebook).WithContext("marker " + family));
  if (id < 0 || id >= static_cast<int>(codebook->codes.size())) {
    return Status::Error("marker " + family + " id " + std::to_string(id) + " out of range [0, " +
                         std::to_string(codebook->codes.size()) + ")");
  }
  const uint64_t code = codebook->codes[id];
  std::vector<Disc> black;  // code dots and fillers (marker units)
  std::vector<std::array<double, 2>> centres;
  for (int bit = 0; bit < kStagNumBits; ++bit) {
    if (((code >> bit) & 1) == 0) continue;
    const auto c = StagDotCentre(bit);
    centres.push_back(c);
    black.push_back({c[0], c[1], kStagDotDiameter / 2});
  }
  for (size_t i = 0; i < centres.size(); ++i) {
    for (size_t j = i + 1; j < centres.size(); ++j) {
      const double dx = centres[i][0] - centres[j][0];
      const double dy = centres[i][1] - centres[j][1];
      if (std::hypot(dx, dy) < kStagFillerMaxDistance) {
        black.push_back({(centres[i][0] + centres[j][0]) / 2, (centres[i][1] + centres[j][1]) / 2,
                         kStagFillerDiameter / 2});
      }
    }
  }

  const int margin_px = static_cast<int>(std::ceil(kStagQuietZone * pps - 1e-9));
  const int side = pps + 2 * margin_px;
  const double unit_per_px = 1.0 / pps;
  // A pixel whose centre is farther than this from every boundary is uniform.
  const double near = 0.75 * unit_per_px;
  constexpr int kSub = 8;  // supersampling of boundary pixels: 8 x 8
  // Bin the discs on a coarse grid over the marker so each pixel only tests
  // the few discs that can reach it.
  constexpr int kBins = 16;
  std::vector<std::vector<int>> bins(kBins * kBins);
  for (size_t i = 0; i < black.size(); ++i) {
    const Disc& d = black[i];
    const double reach = d.r + near + 1.0 / kBins;
    const int x0 = std::clamp(static_cast<int>((d.x - reach) * kBins), 0, kBins - 1);
    const int x1 = std::clamp(static_cast<int>((d.x + reach) * kBins), 0, kBins - 1);
    const int y0 = std::clamp(static_cast<int>((d.y - reach) * kBins), 0, kBins - 1);
    const int y1 = std::clamp(static_cast<int>((d.y + reach) * kBins), 0, kBins - 1);
    for (int by = y0; by <= y1; ++by) {
      for (int bx = x0; bx <= x1; ++bx) bins[by * kBins + bx].push_back(static_cast<int>(i));
    }
  }
  const double disc_in = (kStagDiscRadius - near) * (kStagDiscRadius - near);
  const double disc_out = (kStagDiscRadius + near) * (kStagDiscRadius + near);
  std::vector<const Disc*> candidates;
  out->gray8.create(side, side, CV_8UC1);
  for (int r = 0; r < side; ++r) {
    uint8_t* row = out->gray8.ptr<uint8_t>(r);
    for (int c = 0; c < side; ++c) {
      const double uc = (c + 0.5 - margin_px) * unit_per_px;
      const double vc = (r + 0.5 - margin_px) * unit_per_px;
      if (uc < -near || uc > 1 + near || vc < -near || vc > 1 + near) {
        row[c] = 255;  // quiet zone
        continue;
      }
      bool boundary = std::abs(uc) < near || std::abs(uc - 1) < near || std::abs(vc) < near ||
                      std::abs(vc - 1) < near;
      const double rc2 = (uc - 0.5) * (uc - 0.5) + (vc - 0.5) * (vc - 0.5);
      boundary = boundary || (rc2 > disc_in && rc2 < disc_out);
      candidates.clear();
      if (rc2 < disc_out) {
        const int bx = std::clamp(static_cast<int>(uc * kBins), 0, kBins - 1);
        const int by = std::clamp(static_cast<int>(vc * kBins), 0, kBins - 1);
        for (int i : bins[by * kBins + bx]) {
          const Disc& d = black[i];
          const double dist2 = (uc - d.x) * (uc - d.x) + (vc - d.y) * (vc - d.y);
          const double outer = (d.r + near) * (d.r + near);
          if (dist2 < outer) {
            candidates.push_back(&d);
            const double inner = d.r > near ? (d.r - near) * (d.r - near) : 0.0;
            if (dist2 > inner) boundary = true;
          }
        }
      }
      auto is_black = [&](double u, double v) {
        if (u < 0 || u >= 1 || v < 0 || v >= 1) return false;
        const double du = u - 0.5, dv = v - 0.5;
        if (du * du + dv * dv >= kStagDiscRadius * kStagDiscRadius) return true;
        for (const Disc* d : candidates) {
          const double ex = u - d->x, ey = v - d->y;
          if (ex * ex + ey * ey < d->r * d->r) return true;
        }
        return false;
      };
      double white = 0.0;
      if (!boundary) {
        white = is_black(uc, vc) ? 0.0 : 1.0;
      } else {
        int count = 0;
        for (int sy = 0; sy < kSub; ++sy) {
          for (int sx = 0; sx < kSub; ++sx) {
            const double u = (c + (sx + 0.5) / kSub - margin_px) * unit_per_px;
            const double v = (r + (sy + 0.5) / kSub - margin_px) * unit_per_px;
            count += is_black(u, v) ? 0 : 1;
          }
        }
        white = static_cast<double>(count) / (kSub * kSub);
      }
      row[c] = static_cast<uint8_t>(std::lround(255.0 * white));
    }
  }
  out->size_square = cv::Rect2d(margin_px, margin_px, pps, pps);
  return Status::Ok();
}

}  // namespace

std::vector<std::string> MarkerTextureFamilies() {
  std::vector<std::string> names;
  for (int hd = 11; hd <= 23; hd += 2) names.push_back("stag-hd" + std::to_string(hd));
  for (const AprilTagFamilyInfo& info : kAprilTagFamilies) names.push_back(info.name);
  for (const ArucoDictInfo& info : kArucoDicts) names.push_back(std::string("aruco-") + info.name);
  return names;
}

Status RenderMarkerTexture(const std::string& family, int id, int pixels_per_square_side,
                           MarkerTexture* out) {
  if (pixels_per_square_side < 8 || pixels_per_square_side > 8192) {
    return Status::Error("marker texture for " + family + ": pixels_per_square_side " +
                         std::to_string(pixels_per_square_side) + " outside [8, 8192]");
  }
  if (family.rfind("stag-", 0) == 0) {
    int hd = 0;
    KERF_RETURN_IF_ERROR(StagHammingDistanceFromFamily(family, &hd));
    return RenderStag(family, hd, id, pixels_per_square_side, out);
  }
  if (apriltag_family_t* fam = AprilTagFamily(family)) {
    return RenderAprilTag(family, fam, id, pixels_per_square_side, out);
  }
  if (cv::Ptr<cv::aruco::Dictionary> dict = ArucoDictionary(family)) {
    return RenderAruco(family, dict, id, pixels_per_square_side, out);
  }
  return UnknownFamily(family);
}

Status MarkerFamilyIdCount(const std::string& family, int* count) {
  if (family.rfind("stag-", 0) == 0) {
    int hd = 0;
    KERF_RETURN_IF_ERROR(StagHammingDistanceFromFamily(family, &hd));
    const StagCodebook* codebook = nullptr;
    KERF_RETURN_IF_ERROR(GetDefaultStagCodebook(hd, &codebook));
    *count = static_cast<int>(codebook->codes.size());
    return Status::Ok();
  }
  if (apriltag_family_t* fam = AprilTagFamily(family)) {
    *count = static_cast<int>(fam->ncodes);
    return Status::Ok();
  }
  if (cv::Ptr<cv::aruco::Dictionary> dict = ArucoDictionary(family)) {
    *count = dict->bytesList.rows;
    return Status::Ok();
  }
  return UnknownFamily(family);
}

Status MarkerFamilyTileRatio(const std::string& family, double* ratio) {
  if (family.rfind("stag-", 0) == 0) {
    int hd = 0;
    KERF_RETURN_IF_ERROR(StagHammingDistanceFromFamily(family, &hd));
    *ratio = kStagTileSide;
    return Status::Ok();
  }
  if (apriltag_family_t* fam = AprilTagFamily(family)) {
    *ratio = static_cast<double>(fam->total_width) / fam->width_at_border;
    return Status::Ok();
  }
  if (ArucoDictionary(family)) {
    *ratio = 1.0 + 2.0 * kArucoQuietZone;
    return Status::Ok();
  }
  return UnknownFamily(family);
}

}  // namespace kerf
