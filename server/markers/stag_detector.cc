#include "server/markers/stag_detector.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "server/markers/corner_occlusion.h"
#include "server/markers/isolated_edge_refine.h"
#include "server/markers/stag_disc_refine.h"
#include "server/markers/stag_reader.h"

namespace kerf {
namespace {

// Soft decisions only where blur greys the dots: small tags. (The full scan
// costs ~1 ms on the benchmark machine; big tags read cleanly anyway.)
constexpr double kSoftDecodingMaxSidePx = 32.0;
// Tags smaller than this (sqrt of the quad's area, pixels) get one corrected
// bit less: a wrong id was read at 10 px with 5 corrections (fisheye mapping
// sequence, docs/benchmarks/markers.md).
constexpr double kSmallTagPx = 12.0;

// True when `p` lies inside the convex quad `q` (corners clockwise in the
// image, positive QuadSignedArea).
bool InsideQuad(const Quad& q, const Eigen::Vector2d& p) {
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d e = q[(i + 1) % 4] - q[i];
    const Eigen::Vector2d d = p - q[i];
    if (e.x() * d.y() - e.y() * d.x() < 0.0) return false;
  }
  return true;
}

}  // namespace

Status StagDetector::Create(const MarkerDetectorOptions& options,
                            std::unique_ptr<StagDetector>* detector) {
  KERF_RETURN_IF_ERROR(options.Check());
  int hd = 0;
  KERF_RETURN_IF_ERROR(StagHammingDistanceFromFamily(options.family, &hd));
  if (options.stag_codebook_path.empty()) {
    const StagCodebook* codebook = nullptr;
    KERF_RETURN_IF_ERROR(GetDefaultStagCodebook(hd, &codebook));
    *detector = std::make_unique<StagDetector>(options, *codebook);
  } else {
    StagCodebook codebook;
    KERF_RETURN_IF_ERROR(LoadStagCodebook(hd, options.stag_codebook_path, &codebook));
    *detector = std::make_unique<StagDetector>(options, codebook);
  }
  return Status::Ok();
}

StagDetector::StagDetector(const MarkerDetectorOptions& options, const StagCodebook& codebook)
    : options_(options), family_(options.family), matcher_(codebook) {
  const int hd = codebook.hamming_distance > 0 ? codebook.hamming_distance : 11;
  // Default: one bit below the code's guarantee, (HD - 1) / 2 - 1 (4 for
  // HD11). At 5 bits the workshop sequences gave wrong ids on small and
  // motion-blurred tags (bench_marker_eval; docs/benchmarks/markers.md).
  max_hamming_ =
      options.stag_max_hamming >= 0 ? options.stag_max_hamming : std::max(0, (hd - 1) / 2 - 1);
}

std::vector<MarkerDetection> StagDetector::Detect(const cv::Mat& image) {
  counts_ = Counts();
  std::vector<MarkerDetection> out;
  const cv::Mat gray = ToGray8(image);
  if (gray.empty() || gray.cols < 8 || gray.rows < 8) return out;

  QuadCandidateOptions quad_options;
  quad_options.min_side_px = options_.min_side_px;
  quad_options.max_side_px = options_.max_side_px;
  quad_options.threshold_window_px = options_.threshold_window_px;
  quad_options.threshold_offset = options_.threshold_offset;
  const std::vector<Quad> candidates = FindQuadCandidates(gray, quad_options, &scratch_);
  const Camera* camera = options_.camera ? &*options_.camera : nullptr;
  Eigen::Vector2d roi_offset = Eigen::Vector2d::Zero();
  if (camera) {
    cv::Size whole;
    cv::Point offset;
    gray.locateROI(whole, offset);
    roi_offset = Eigen::Vector2d(offset.x, offset.y);
  }
  counts_.candidates = static_cast<int>(candidates.size());

  // Any entry closer than best + margin must be seen to refuse the read.
  const int search_distance = std::min(11, max_hamming_ + options_.stag_min_margin - 1);
  // Candidates come largest first. Markers do not overlap, so a candidate
  // centred inside an accepted marker is one of its own blobs (code dots,
  // the disc's outline): skip it before the costly refinement and reads.
  // (Measured: ~40 % of the candidates on stripe views, ~1/3 of the time.)
  std::vector<Quad> accepted_quads;
  for (Quad quad : candidates) {
    const Eigen::Vector2d centre = 0.25 * (quad[0] + quad[1] + quad[2] + quad[3]);
    if (std::any_of(accepted_quads.begin(), accepted_quads.end(),
                    [&](const Quad& a) { return InsideQuad(a, centre); })) {
      ++counts_.skipped_inside;
      continue;
    }
    QuadEdges edges;
    if (options_.stag_edge_blur_px > 0.0) {
      // Edges are located on a slightly blurred copy of the candidate's
      // patch: on very sharp edges bilinear sampling along an oblique normal
      // biases the gradient centroid (see the option for what was measured).
      Eigen::Vector2d lo = quad[0], hi = quad[0];
      for (const Eigen::Vector2d& p : quad) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
      const int pad = static_cast<int>(refine_options_.max_search_px) + 4;
      const cv::Rect rect =
          cv::Rect(
              cv::Point(static_cast<int>(lo.x()) - pad, static_cast<int>(lo.y()) - pad),
              cv::Point(static_cast<int>(hi.x()) + pad + 1, static_cast<int>(hi.y()) + pad + 1)) &
          cv::Rect(0, 0, gray.cols, gray.rows);
      if (rect.width < 8 || rect.height < 8) continue;
      cv::GaussianBlur(gray(rect), patch_, cv::Size(), options_.stag_edge_blur_px);
      const Eigen::Vector2d shift(rect.x, rect.y);
      for (Eigen::Vector2d& p : quad) p -= shift;
      if (!RefineQuadCorners(patch_, refine_options_, &quad, &edges, camera, roi_offset + shift)) {
        continue;
      }
      for (Eigen::Vector2d& p : quad) p += shift;
      for (auto& side : edges.points) {
        for (Eigen::Vector2d& p : side) p += shift;
      }
      if (camera == nullptr) {
        for (Eigen::Vector3d& l : edges.lines) l.z() -= l.head<2>().dot(shift);
      }
    } else if (!RefineQuadCorners(gray, refine_options_, &quad, &edges, camera, roi_offset)) {
      // Near the image border a lens model can fold over (the RunCam's
      // undistortion has no solution in its last ~10 columns): fall back to
      // straight lines in the raw image rather than lose the marker.
      if (camera == nullptr || !RefineQuadCorners(gray, refine_options_, &quad, &edges)) continue;
    }
    ++counts_.refined;
    Eigen::Matrix3d H;
    if (!SquareToQuadHomography(quad, &H)) continue;
    StagBitsRead read;
    if (!ReadStagBits(gray, H, options_.min_contrast, options_.stag_sharpen, &read)) continue;
    // A cheap search first (within 3 bits: the exact chunks only). When the
    // best entry is within 1 bit, every entry that could refuse the read
    // (closer than best + margin) lies within 3 bits, so the decision is
    // already exact; the wide search (~12x the probes) only for the rest.
    constexpr int kQuickSearch = 3;
    StagCodeMatch match = matcher_.Match(read.code, kQuickSearch);
    int searched = kQuickSearch;
    if (!(match.id >= 0 && match.distance + options_.stag_min_margin - 1 <= kQuickSearch)) {
      match = matcher_.Match(read.code, search_distance);
      searched = search_distance;
    }
    // Runner-ups beyond the search radius are known only to be farther.
    int runner_up = std::min(match.runner_up, searched + 1);
    // Below kSmallTagPx a code dot is at most ~1 px wide and reads are
    // mostly guesses: one bit less is corrected (hard and soft).
    const double side = std::sqrt(QuadSignedArea(quad));
    const int max_hamming = side < kSmallTagPx ? std::max(0, max_hamming_ - 1) : max_hamming_;
    bool accepted = match.id >= 0 && match.distance <= max_hamming &&
                    runner_up - match.distance >= options_.stag_min_margin;
    double margin = runner_up - match.distance;
    const int num_weak = std::popcount(read.weak);
    if (!accepted && options_.stag_soft_decoding && side < kSoftDecodingMaxSidePx &&
        num_weak >= 1 && num_weak <= 16 && matcher_.Match(read.code, 11).distance <= 11) {
      // Soft decision for reads that look like a marker (some entry within
      // 11 bits): a weak bit's disagreement costs half a bit. Same limits in
      // half bits, a full scan for the runner-up, and at most 2 disagreeing
      // strong bits (blur greys dots; it rarely flips a confident one).
      const StagCodeMatch soft = matcher_.MatchSoftBruteForce(read.code, read.weak);
      const uint64_t expected =
          soft.id >= 0 ? RotateStagCode(matcher_.code(soft.id), soft.quarter_turns) : 0;
      const int strong_errors = std::popcount((expected ^ read.code) & ~read.weak & kStagCodeMask);
      if (soft.id >= 0 && strong_errors <= 2 && soft.distance <= 2 * max_hamming &&
          soft.runner_up - soft.distance >= 2 * options_.stag_min_margin) {
        accepted = true;
        match = soft;
        match.distance = StagHammingDistance(read.code, expected);
        margin = 0.5 * (soft.runner_up - soft.distance);
        ++counts_.soft_decoded;
      }
    }
    if (!accepted) continue;
    accepted_quads.push_back(quad);

    if (options_.stag_ellipse_refinement) {
      Eigen::Matrix3d refined = H;
      if (RefineStagHomographyWithDisc(gray, edges, &refined)) {
        for (int i = 0; i < 4; ++i) {
          static const double kUnit[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
          quad[i] = MapHomography(refined, kUnit[i][0], kUnit[i][1]);
        }
      }
    }

    MarkerDetection det;
    det.family = family_;
    det.id = match.id;
    // The read code is the id's code turned counter-clockwise r times: the
    // printed corner i sits at candidate position i - r.
    if (options_.isolated_edge_refinement) {
      // Fit the sides again where their edges are isolated (away from the
      // disc: isolated_edge_refine.h), blended in with the blur: on sharp
      // views the first fit is as unbiased and, with every edge point, less
      // noisy; keep the first fit if this one fails.
      const double weight = IsolatedEdgeWeight(edges.gradient_spread_px);
      Quad isolated = quad;
      const QuadRefineOptions clean = StagIsolatedEdgeOptions(refine_options_, side);
      if (weight > 0.0 &&
          (RefineQuadCorners(gray, clean, &isolated, nullptr, camera, roi_offset) ||
           (camera != nullptr && RefineQuadCorners(gray, clean, &(isolated = quad))))) {
        for (int i = 0; i < 4; ++i) quad[i] += weight * (isolated[i] - quad[i]);
        ++counts_.isolated_refined;
      }
    }
    if (options_.drop_occluded_corners &&
        CheckCornerOcclusion(gray, quad, read.black, read.white).occluded_corner >= 0) {
      // A corner hidden by a chip or the tool head: its lines were fitted
      // partly on the occluder (corner_occlusion.h). Never report it.
      ++counts_.occluded;
      continue;
    }
    for (int i = 0; i < 4; ++i) det.corners[i] = quad[(i - match.quarter_turns + 4) % 4];
    det.hamming = match.distance;
    det.margin = margin;
    det.quality = std::clamp(read.separation, 0.0, 1.0) *
                  (1.0 - std::min(1.0, static_cast<double>(match.distance) / (max_hamming_ + 1)));
    out.push_back(det);
  }
  // One detection per id: keep the cleanest read (a duplicate is the same
  // marker found twice, or a misread we must not trust either way).
  std::sort(out.begin(), out.end(), [](const MarkerDetection& a, const MarkerDetection& b) {
    return a.id != b.id ? a.id < b.id : a.hamming < b.hamming;
  });
  out.erase(
      std::unique(out.begin(), out.end(),
                  [](const MarkerDetection& a, const MarkerDetection& b) { return a.id == b.id; }),
      out.end());
  counts_.decoded = static_cast<int>(out.size());
  return out;
}

}  // namespace kerf
