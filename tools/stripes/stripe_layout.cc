#include "tools/stripes/stripe_layout.h"

#include <cairo-pdf.h>
#include <cairo-svg.h>
#include <cairo.h>

#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>

#include "server/markers/marker_texture.h"
#include "server/markers/stag_codebook.h"
#include "server/markers/stag_geometry.h"

namespace kerf {
namespace {

constexpr double kPointsPerMm = 72.0 / 25.4;

Status RollWidth(const std::string& paper, double* width_mm) {
  if (paper == "A0" || paper == "a0") {
    *width_mm = 841.0;
  } else if (paper == "A3" || paper == "a3") {
    *width_mm = 297.0;
  } else if (paper == "A4" || paper == "a4") {
    *width_mm = 210.0;
  } else {
    return Status::Error("paper must be A0, A3 or A4 (roll widths 841, 297, 210 mm), got '" +
                         paper + "'");
  }
  return Status::Ok();
}

// One STag drawn in marker units (black square [0,1]^2, y down) by the
// current transform.
void DrawStag(cairo_t* cr, uint64_t code) {
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_rectangle(cr, 0, 0, 1, 1);
  cairo_fill(cr);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_arc(cr, 0.5, 0.5, kStagDiscRadius, 0, 2 * std::numbers::pi);
  cairo_fill(cr);
  cairo_set_source_rgb(cr, 0, 0, 0);
  std::vector<std::array<double, 2>> dots;
  for (int bit = 0; bit < kStagNumBits; ++bit) {
    if (((code >> bit) & 1) == 0) continue;
    const auto c = StagDotCentre(bit);
    dots.push_back(c);
    cairo_new_sub_path(cr);
    cairo_arc(cr, c[0], c[1], kStagDotDiameter / 2, 0, 2 * std::numbers::pi);
  }
  // Fillers join neighbouring black dots (as the printed STag stripes do).
  for (size_t i = 0; i < dots.size(); ++i) {
    for (size_t j = i + 1; j < dots.size(); ++j) {
      if (std::hypot(dots[i][0] - dots[j][0], dots[i][1] - dots[j][1]) < kStagFillerMaxDistance) {
        cairo_new_sub_path(cr);
        cairo_arc(cr, 0.5 * (dots[i][0] + dots[j][0]), 0.5 * (dots[i][1] + dots[j][1]),
                  kStagFillerDiameter / 2, 0, 2 * std::numbers::pi);
      }
    }
  }
  cairo_fill(cr);
}

// An AprilTag or ArUco marker drawn in marker units (its size square
// [0,1]^2, y down) as black cell rectangles: the family's texture is
// rendered at the smallest scale whose pixels are whole cells (every pixel
// pure black or white), and each row's dark runs become rectangles of one
// path (filled as a union: no seams). `pixels_per_side` caches that scale.
Status DrawCellMarker(cairo_t* cr, const std::string& family, int id, int* pixels_per_side) {
  for (int pps = std::max(8, *pixels_per_side); pps <= 96; ++pps) {
    MarkerTexture tex;
    KERF_RETURN_IF_ERROR(RenderMarkerTexture(family, id, pps, &tex));
    bool pure = true;
    for (int y = 0; y < tex.gray8.rows && pure; ++y) {
      const uint8_t* row = tex.gray8.ptr<uint8_t>(y);
      for (int x = 0; x < tex.gray8.cols; ++x) {
        if (row[x] > 4 && row[x] < 251) {
          pure = false;
          break;
        }
      }
    }
    if (!pure) continue;
    *pixels_per_side = pps;
    const double x0 = tex.size_square.x, y0 = tex.size_square.y;
    cairo_set_source_rgb(cr, 0, 0, 0);
    for (int y = 0; y < tex.gray8.rows; ++y) {
      const uint8_t* row = tex.gray8.ptr<uint8_t>(y);
      for (int x = 0; x < tex.gray8.cols;) {
        if (row[x] >= 128) {
          ++x;
          continue;
        }
        int end = x;
        while (end < tex.gray8.cols && row[end] < 128) ++end;
        cairo_rectangle(cr, (x - x0) / pps, (y - y0) / pps, static_cast<double>(end - x) / pps,
                        1.0 / pps);
        x = end;
      }
    }
    cairo_fill(cr);
    return Status::Ok();
  }
  return Status::Error("stripes: cannot draw " + family + " as whole cells");
}

void Text(cairo_t* cr, double x, double y, double size_mm, const std::string& text,
          bool centre = false) {
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size_mm);
  if (centre) {
    cairo_text_extents_t ext;
    cairo_text_extents(cr, text.c_str(), &ext);
    x -= 0.5 * ext.width + ext.x_bearing;
  }
  cairo_move_to(cr, x, y);
  cairo_show_text(cr, text.c_str());
}

}  // namespace

Status StripeOptions::Check() const {
  if (family.rfind("stag-", 0) == 0) {
    int hd = 0;
    KERF_RETURN_IF_ERROR(StagHammingDistanceFromFamily(family, &hd));
  } else {
    // AprilTag and ArUco: whatever marker_texture.h draws.
    int ids = 0;
    KERF_RETURN_IF_ERROR(MarkerFamilyIdCount(family, &ids).WithContext("stripes: family"));
  }
  if (first_stripe < 0) return Status::Error("--first-stripe must be >= 0");
  if (count < 1) return Status::Error("--count must be >= 1");
  if (tags_per_stripe < 1) return Status::Error("tags per stripe must be >= 1");
  if (!(marker_size_mm > 1.0 && marker_size_mm < 500.0)) {
    return Status::Error("marker size must be in (1, 500) mm");
  }
  double roll = 0.0;
  return RollWidth(paper, &roll);
}

Status ComputeStripeLayout(const StripeOptions& o, StripeLayout* layout) {
  KERF_RETURN_IF_ERROR(o.Check());
  double ratio = 1.25;
  KERF_RETURN_IF_ERROR(MarkerFamilyTileRatio(o.family, &ratio));
  double roll = 0.0;
  KERF_RETURN_IF_ERROR(RollWidth(o.paper, &roll));
  layout->pitch_mm = ratio * o.marker_size_mm;
  layout->stripe_length_mm = o.tags_per_stripe * layout->pitch_mm;
  layout->page_width_mm = layout->stripe_length_mm + 2 * (o.margin_mm + o.label_width_mm);
  layout->page_height_mm = roll;
  // Room below the stripes for the scale bar (12 mm).
  const double usable = roll - 2 * o.margin_mm - 12.0;
  layout->stripes_per_page =
      static_cast<int>(std::floor((usable + o.gap_mm) / (layout->pitch_mm + o.gap_mm)));
  if (layout->stripes_per_page < 1) {
    return Status::Error("stripes of " + std::to_string(layout->pitch_mm) +
                         " mm do not fit across a " + o.paper + " roll");
  }
  layout->num_pages = (o.count + layout->stripes_per_page - 1) / layout->stripes_per_page;
  return Status::Ok();
}

Status StripeIds(const StripeOptions& o, int stripe, std::vector<int>* ids) {
  int count = 0;
  KERF_RETURN_IF_ERROR(MarkerFamilyIdCount(o.family, &count));
  const long first = static_cast<long>(stripe) * o.tags_per_stripe;
  const long last = first + o.tags_per_stripe - 1;
  if (stripe < 0 || last >= count) {
    return Status::Error("stripe " + std::to_string(stripe) + " would need ids " +
                         std::to_string(first) + ".." + std::to_string(last) + " but " + o.family +
                         " has " + std::to_string(count) + " ids (stripes 0.." +
                         std::to_string(count / o.tags_per_stripe - 1) + ")");
  }
  ids->clear();
  for (long id = first; id <= last; ++id) ids->push_back(static_cast<int>(id));
  return Status::Ok();
}

Status DrawStripePage(const StripeOptions& o, int page, cairo_t* cr) {
  StripeLayout layout;
  KERF_RETURN_IF_ERROR(ComputeStripeLayout(o, &layout));
  if (page < 0 || page >= layout.num_pages) return Status::Error("no page " + std::to_string(page));
  const bool stag = o.family.rfind("stag-", 0) == 0;
  const StagCodebook* codebook = nullptr;
  if (stag) {
    int hd = 0;
    KERF_RETURN_IF_ERROR(StagHammingDistanceFromFamily(o.family, &hd));
    KERF_RETURN_IF_ERROR(GetDefaultStagCodebook(hd, &codebook));
  }
  int cell_pps = 8;

  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  const double s = o.marker_size_mm;
  const double quiet = 0.5 * (layout.pitch_mm - s);
  const double x0 = o.margin_mm + o.label_width_mm;
  for (int i = 0; i < layout.stripes_per_page; ++i) {
    const int stripe = o.first_stripe + page * layout.stripes_per_page + i;
    if (stripe >= o.first_stripe + o.count) break;
    std::vector<int> ids;
    KERF_RETURN_IF_ERROR(StripeIds(o, stripe, &ids));
    const double y0 = o.margin_mm + i * (layout.pitch_mm + o.gap_mm);
    // Thin cut marks at the stripe's long edges (outside the quiet zone).
    cairo_set_source_rgb(cr, 0.6, 0.6, 0.6);
    cairo_set_line_width(cr, 0.15);
    for (double y : {y0, y0 + layout.pitch_mm}) {
      cairo_move_to(cr, x0 - 4.0, y);
      cairo_line_to(cr, x0 - 1.0, y);
      cairo_move_to(cr, x0 + layout.stripe_length_mm + 1.0, y);
      cairo_line_to(cr, x0 + layout.stripe_length_mm + 4.0, y);
    }
    cairo_stroke(cr);
    for (size_t k = 0; k < ids.size(); ++k) {
      const double tx = x0 + k * layout.pitch_mm;
      cairo_save(cr);
      cairo_translate(cr, tx + quiet, y0 + quiet);
      cairo_scale(cr, s, s);
      if (stag) {
        DrawStag(cr, codebook->codes[ids[k]]);
      } else {
        const Status drawn = DrawCellMarker(cr, o.family, ids[k], &cell_pps);
        if (!drawn.ok()) {
          cairo_restore(cr);
          return drawn;
        }
      }
      cairo_restore(cr);
      // The id, tiny, in the quiet zone at the black square's top-left (STag
      // only: AprilTag's margin around the border square holds data cells in
      // some families, and ArUco's is under a cell wide).
      if (stag) {
        cairo_set_source_rgb(cr, 0.35, 0.35, 0.35);
        Text(cr, tx + 0.3, y0 + 0.75 * quiet, 0.5 * quiet, std::to_string(ids[k]));
      }
    }
    cairo_set_source_rgb(cr, 0, 0, 0);
    const double mid = y0 + 0.5 * layout.pitch_mm;
    std::string number = std::to_string(stripe);
    number.insert(0, 1, '#');  // (not "#" + ...: GCC 12 -Wrestrict false positive)
    Text(cr, o.margin_mm + 0.5, mid - 1.0, 2.2, number);
    Text(cr, o.margin_mm + 0.5, mid + 2.5, 2.0, std::to_string(ids.front()));
    Text(cr, x0 + layout.stripe_length_mm + 0.8, mid + 1.0, 2.0, std::to_string(ids.back()));
  }
  // Scale bar: 100 mm with 10 mm ticks, to check the printer's scale.
  const double by = layout.page_height_mm - o.margin_mm - 4.0;
  const double bx = x0;
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_rectangle(cr, bx, by - 1.0, 100.0, 1.0);
  cairo_fill(cr);
  cairo_set_line_width(cr, 0.2);
  for (int t = 0; t <= 10; ++t) {
    cairo_move_to(cr, bx + 10.0 * t, by - (t % 5 == 0 ? 3.0 : 2.0));
    cairo_line_to(cr, bx + 10.0 * t, by);
  }
  cairo_stroke(cr);
  char caption[256];
  std::snprintf(caption, sizeof caption,
                "100 mm  |  %s, black squares %.1f mm at %.1f mm pitch: measure before sticking  "
                "|  stripes %d-%d, page %d/%d",
                o.family.c_str(), s, layout.pitch_mm, o.first_stripe, o.first_stripe + o.count - 1,
                page + 1, layout.num_pages);
  Text(cr, bx + 104.0, by, 2.5, caption);
  return Status::Ok();
}

Status WriteStripes(const StripeOptions& o, const std::string& path,
                    std::vector<std::string>* written) {
  StripeLayout layout;
  KERF_RETURN_IF_ERROR(ComputeStripeLayout(o, &layout));
  // Every stripe's ids must exist before anything is written.
  for (int k = 0; k < o.count; ++k) {
    std::vector<int> ids;
    KERF_RETURN_IF_ERROR(StripeIds(o, o.first_stripe + k, &ids));
  }
  const std::filesystem::path out(path);
  const std::string ext = out.extension().string();
  const bool pdf = ext == ".pdf";
  if (!pdf && ext != ".svg") {
    return Status::Error("output '" + path + "' must end in .pdf or .svg");
  }
  std::vector<std::string> targets;
  if (pdf) {
    targets.push_back(path);
  } else {
    for (int p = 0; p < layout.num_pages; ++p) {
      if (p == 0) {
        targets.push_back(path);
      } else {
        targets.push_back(
            (out.parent_path() / (out.stem().string() + "-" + std::to_string(p + 1) + ".svg"))
                .string());
      }
    }
  }
  const double w_pt = layout.page_width_mm * kPointsPerMm;
  const double h_pt = layout.page_height_mm * kPointsPerMm;
  for (size_t t = 0; t < targets.size(); ++t) {
    const std::string tmp = targets[t] + ".tmp";
    cairo_surface_t* surface = pdf ? cairo_pdf_surface_create(tmp.c_str(), w_pt, h_pt)
                                   : cairo_svg_surface_create(tmp.c_str(), w_pt, h_pt);
    if (cairo_surface_status(surface) != CAIRO_STATUS_SUCCESS) {
      cairo_surface_destroy(surface);
      return Status::Error("cannot create '" + tmp + "'");
    }
    if (!pdf) cairo_svg_surface_set_document_unit(surface, CAIRO_SVG_UNIT_MM);
    cairo_t* cr = cairo_create(surface);
    cairo_scale(cr, kPointsPerMm, kPointsPerMm);
    Status status;
    const int first_page = pdf ? 0 : static_cast<int>(t);
    const int last_page = pdf ? layout.num_pages - 1 : static_cast<int>(t);
    for (int p = first_page; p <= last_page && status.ok(); ++p) {
      status = DrawStripePage(o, p, cr);
      cairo_show_page(cr);
    }
    cairo_destroy(cr);
    cairo_surface_finish(surface);
    const cairo_status_t cs = cairo_surface_status(surface);
    cairo_surface_destroy(surface);
    if (!status.ok() || cs != CAIRO_STATUS_SUCCESS) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      return status.ok() ? Status::Error("cairo failed writing '" + tmp +
                                         "': " + cairo_status_to_string(cs))
                         : status;
    }
    // cairo has closed the file; make it durable, then move it in place.
    if (FILE* f = std::fopen(tmp.c_str(), "rb+")) {
      std::fflush(f);
      fsync(fileno(f));
      std::fclose(f);
    }
    std::error_code ec;
    std::filesystem::rename(tmp, targets[t], ec);
    if (ec)
      return Status::Error("cannot rename '" + tmp + "' to '" + targets[t] + "': " + ec.message());
    if (written) written->push_back(targets[t]);
  }
  return Status::Ok();
}

}  // namespace kerf
