#include "server/tracking/pose_evaluation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "server/core/atomic_file.h"
#include "server/core/tum_trajectory.h"

namespace kerf {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

std::string Trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::stringstream ss(line);
  while (std::getline(ss, cell, ',')) out.push_back(Trim(cell));
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

double Quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  const double pos = q * (sorted.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (pos - lo) * (sorted[hi] - sorted[lo]);
}

// Index of the estimate nearest to `t` in `sorted`, or -1 beyond `tolerance`.
int Nearest(const std::vector<EvalPose>& sorted, double t, double tolerance) {
  const auto it = std::lower_bound(sorted.begin(), sorted.end(), t,
                                   [](const EvalPose& p, double v) { return p.timestamp < v; });
  int best = -1;
  double best_dt = tolerance;
  for (auto c : {it, it == sorted.begin() ? it : it - 1}) {
    if (c == sorted.end()) continue;
    const double dt = std::abs(c->timestamp - t);
    if (dt <= best_dt) {
      best_dt = dt;
      best = static_cast<int>(c - sorted.begin());
    }
  }
  return best;
}

bool FitAlignment(const std::vector<const EvalPose*>& est, const std::vector<const EvalPose*>& gt,
                  bool use_orientation, Rigid3d* T_gt_est) {
  std::vector<Eigen::Vector3d> src, dst;
  for (size_t i = 0; i < est.size(); ++i) {
    src.push_back(est[i]->T.translation());
    dst.push_back(gt[i]->T.translation());
  }
  Sim3d sim;
  if (!use_orientation && src.size() >= 3 && UmeyamaFit(src, dst, false, &sim)) {
    *T_gt_est = sim.Rigid();
    return true;
  }
  // Orientation points (or degenerate centres): add points along each
  // camera's x and y axes.
  for (size_t i = 0; i < est.size(); ++i) {
    for (int axis = 0; axis < 2; ++axis) {
      src.push_back(est[i]->T * Eigen::Vector3d(axis == 0 ? 0.05 : 0.0, axis == 1 ? 0.05 : 0.0, 0));
      dst.push_back(gt[i]->T * Eigen::Vector3d(axis == 0 ? 0.05 : 0.0, axis == 1 ? 0.05 : 0.0, 0));
    }
  }
  if (src.size() >= 3 && UmeyamaFit(src, dst, false, &sim)) {
    *T_gt_est = sim.Rigid();
    return true;
  }
  return false;
}

OperationEvaluation EvaluateSpan(const PoseEvaluationOptions& options,
                                 const std::vector<EvalPose>& est, const std::vector<EvalPose>& gt,
                                 const Operation& op) {
  OperationEvaluation e;
  e.name = op.name;
  e.start = op.start;
  e.end = op.end;
  std::vector<const EvalPose*> gt_in;
  for (const EvalPose& g : gt) {
    if (g.timestamp >= op.start && g.timestamp <= op.end) gt_in.push_back(&g);
  }
  e.gt_frames = static_cast<int>(gt_in.size());
  std::vector<int> match(gt_in.size(), -1);
  std::vector<const EvalPose*> align_est, align_gt;
  for (size_t i = 0; i < gt_in.size(); ++i) {
    match[i] = Nearest(est, gt_in[i]->timestamp, options.max_time_difference_s);
    if (match[i] < 0) continue;
    ++e.tracked_frames;
    const EvalPose& p = est[match[i]];
    if (p.tags < 0 || p.tags > options.alignment_min_tags_exclusive) {
      align_est.push_back(&p);
      align_gt.push_back(gt_in[i]);
    }
  }
  e.alignment_frames = static_cast<int>(align_est.size());
  if (options.align) {
    e.aligned = FitAlignment(align_est, align_gt, options.alignment_uses_orientation, &e.T_gt_est);
  }
  std::vector<double> pos, rot, tags;
  std::array<int, 5> per_fifth = {0, 0, 0, 0, 0}, covered = {0, 0, 0, 0, 0};
  const double span = op.end - op.start;
  for (size_t i = 0; i < gt_in.size(); ++i) {
    FrameError f;
    f.timestamp = gt_in[i]->timestamp;
    int fifth = span > 0 ? static_cast<int>(std::floor((f.timestamp - op.start) / span * 5.0)) : 0;
    fifth = std::clamp(fifth, 0, 4);
    ++per_fifth[fifth];
    if (match[i] >= 0) {
      const EvalPose& p = est[match[i]];
      const Rigid3d T = e.T_gt_est * p.T;
      f.tracked = true;
      f.position_mm = 1000.0 * (T.translation() - gt_in[i]->T.translation()).norm();
      f.rotation_deg = kRadToDeg * RotationAngleBetween(T.linear(), gt_in[i]->T.linear());
      f.tags = p.tags;
      pos.push_back(f.position_mm);
      rot.push_back(f.rotation_deg);
      if (p.tags >= 0) tags.push_back(p.tags);
      ++covered[fifth];
    }
    e.frames.push_back(f);
  }
  e.position_mm = ComputeErrorStats(pos);
  e.rotation_deg = ComputeErrorStats(rot);
  e.tags = ComputeErrorStats(tags);
  e.coverage_percent = e.gt_frames > 0 ? 100.0 * e.tracked_frames / e.gt_frames : 0.0;
  for (int k = 0; k < 5; ++k) {
    e.cfv_percent[k] = per_fifth[k] > 0 ? 100.0 * covered[k] / per_fifth[k] : 0.0;
  }
  return e;
}

std::string SanitizeName(const std::string& name) {
  std::string out;
  for (char c : name) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-') ? c : '_';
  return out.empty() ? "op" : out;
}

std::string Format(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, v);
  return buf;
}

// One panel of a time plot: values over time in [x0, x1] x [y0, y1] pixels.
void DrawSeries(cv::Mat& img, const cv::Rect& box, const std::vector<FrameError>& frames, double t0,
                double t1, bool rotation, const std::string& label) {
  cv::rectangle(img, box, cv::Scalar(0, 0, 0), 1);
  double vmax = 0.0;
  for (const FrameError& f : frames) {
    if (f.tracked) vmax = std::max(vmax, rotation ? f.rotation_deg : f.position_mm);
  }
  vmax = vmax > 0 ? vmax * 1.1 : 1.0;
  const double dt = t1 > t0 ? t1 - t0 : 1.0;
  auto px = [&](double t, double v) {
    return cv::Point(box.x + static_cast<int>((t - t0) / dt * box.width),
                     box.y + box.height - static_cast<int>(std::min(v, vmax) / vmax * box.height));
  };
  for (int k = 1; k < 4; ++k) {
    const int y = box.y + box.height * k / 4;
    cv::line(img, {box.x, y}, {box.x + box.width, y}, cv::Scalar(220, 220, 220), 1);
    cv::putText(img, Format("%.3g", vmax * (4 - k) / 4), {box.x - 58, y + 4},
                cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
  }
  cv::Point prev(-1, -1);
  for (const FrameError& f : frames) {
    if (!f.tracked) {
      const int x = px(f.timestamp, 0).x;
      cv::line(img, {x, box.y + box.height - 6}, {x, box.y + box.height}, cv::Scalar(0, 0, 220), 1);
      prev = cv::Point(-1, -1);
      continue;
    }
    const cv::Point p = px(f.timestamp, rotation ? f.rotation_deg : f.position_mm);
    if (prev.x >= 0) cv::line(img, prev, p, cv::Scalar(180, 90, 0), 1, cv::LINE_AA);
    prev = p;
  }
  cv::putText(img, label, {box.x + 6, box.y + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
}

Status WritePng(const std::string& path, const cv::Mat& img) {
  std::vector<uchar> png;
  try {
    if (!cv::imencode(".png", img, png)) return Status::Error(path + ": cannot encode PNG");
  } catch (const cv::Exception& e) {
    return Status::Error(path + ": cannot encode PNG: " + e.what());
  }
  return WriteFileAtomically(
      path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

Status PlotSpan(const OperationEvaluation& e, const std::string& prefix,
                std::vector<std::string>* paths) {
  const std::string base = prefix + SanitizeName(e.name);
  {
    cv::Mat img(520, 960, CV_8UC3, cv::Scalar(255, 255, 255));
    const std::string title = e.name + ": position " + Format("%.3f", e.position_mm.mean) +
                              " mm mean, rotation " + Format("%.4f", e.rotation_deg.mean) +
                              " deg mean, coverage " + Format("%.1f", e.coverage_percent) + " %";
    cv::putText(img, title, {70, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    DrawSeries(img, cv::Rect(70, 40, 860, 200), e.frames, e.start, e.end, false,
               "position error (mm)");
    DrawSeries(img, cv::Rect(70, 270, 860, 200), e.frames, e.start, e.end, true,
               "rotation error (deg)");
    cv::putText(img,
                "time (s) from " + Format("%.3f", e.start) + ", span " +
                    Format("%.2f", e.end - e.start) + " s; red ticks: no pose",
                {70, 500}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    KERF_RETURN_IF_ERROR(WritePng(base + "_error.png", img));
    if (paths) paths->push_back(base + "_error.png");
  }
  {
    cv::Mat img(360, 520, CV_8UC3, cv::Scalar(255, 255, 255));
    const cv::Rect box(60, 40, 420, 260);
    cv::rectangle(img, box, cv::Scalar(0, 0, 0), 1);
    const int goal_y = box.y + box.height - static_cast<int>(0.98 * box.height);
    cv::line(img, {box.x, goal_y}, {box.x + box.width, goal_y}, cv::Scalar(0, 160, 0), 1);
    for (int k = 0; k < 5; ++k) {
      const int w = box.width / 5;
      const int h = static_cast<int>(e.cfv_percent[k] / 100.0 * box.height);
      cv::rectangle(img, cv::Rect(box.x + k * w + 8, box.y + box.height - h, w - 16, h),
                    cv::Scalar(180, 90, 0), cv::FILLED);
      cv::putText(img, Format("%.1f%%", e.cfv_percent[k]),
                  {box.x + k * w + 12, box.y + box.height - h - 6}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                  cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      cv::putText(img, "fifth " + std::to_string(k + 1),
                  {box.x + k * w + 14, box.y + box.height + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                  cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
    cv::putText(img, e.name + ": CFV per fifth (green: 98 % goal)", {60, 26},
                cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    KERF_RETURN_IF_ERROR(WritePng(base + "_cfv.png", img));
    if (paths) paths->push_back(base + "_cfv.png");
  }
  return Status::Ok();
}

}  // namespace

bool PoseEvaluationOptions::Check(std::string* error) const {
  if (!(max_time_difference_s >= 0.0)) {
    if (error) *error = "pose evaluation options: max_time_difference_s must be >= 0";
    return false;
  }
  return true;
}

ErrorStats ComputeErrorStats(std::vector<double> v) {
  ErrorStats s;
  s.count = static_cast<int>(v.size());
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  double sum = 0, sum2 = 0;
  for (double x : v) {
    sum += x;
    sum2 += x * x;
  }
  s.mean = sum / v.size();
  s.std = std::sqrt(std::max(0.0, sum2 / v.size() - s.mean * s.mean));
  s.rmse = std::sqrt(sum2 / v.size());
  s.median = Quantile(v, 0.5);
  s.q1 = Quantile(v, 0.25);
  s.q3 = Quantile(v, 0.75);
  s.iqr = s.q3 - s.q1;
  s.max = v.back();
  return s;
}

Status ReadEvalPoses(const std::string& path, std::vector<EvalPose>* poses) {
  poses->clear();
  std::vector<TumPose> tum;
  KERF_RETURN_IF_ERROR(ReadTumTrajectory(path, &tum));
  // Kerf's extras: named columns of the sidecar (8-column files), or
  // columns 9-11 `markers_used rms_px state` of files written before it.
  int tags_column = 0, state_column = 2;
  bool any_extra = false;
  for (const TumPose& t : tum) any_extra = any_extra || !t.extra.empty();
  if (!any_extra) {
    std::vector<std::string> columns;
    bool found = false;
    KERF_RETURN_IF_ERROR(ReadTumSidecar(path, &tum, &columns, &found));
    tags_column = state_column = -1;
    for (size_t i = 0; i < columns.size(); ++i) {
      if (columns[i] == "markers_used") tags_column = static_cast<int>(i);
      if (columns[i] == "state") state_column = static_cast<int>(i);
    }
  }
  auto column = [](const TumPose& t, int i) -> const std::string* {
    return i >= 0 && i < static_cast<int>(t.extra.size()) ? &t.extra[i] : nullptr;
  };
  for (const TumPose& t : tum) {
    if (const std::string* state = column(t, state_column); state && *state == "lost") continue;
    EvalPose p;
    p.timestamp = t.timestamp;
    p.T = t.T;
    if (const std::string* tags_text = column(t, tags_column)) {
      try {
        size_t used = 0;
        const int tags = std::stoi(*tags_text, &used);
        if (used == tags_text->size() && tags >= 0) p.tags = tags;
      } catch (const std::exception&) {
        // Not Kerf's column layout: leave the tag count unknown.
      }
    }
    poses->push_back(p);
  }
  return Status::Ok();
}

Status ReadOperationsCsv(const std::string& path, std::vector<Operation>* operations) {
  operations->clear();
  std::ifstream in(path);
  if (!in) return Status::Error(path + ": cannot open");
  std::string line;
  int line_no = 0;
  int col_name = -1, col_start = -1, col_end = -1;
  bool have_header = false;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string t = Trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::vector<std::string> cells = SplitCsv(t);
    const std::string where = path + ":" + std::to_string(line_no);
    if (!have_header) {
      for (size_t i = 0; i < cells.size(); ++i) {
        const std::string c = Lower(cells[i]);
        if (c == "name" || c == "op" || c == "operation" || c == "label") col_name = int(i);
        if (c == "start" || c == "t_start" || c == "start_time" || c == "begin") col_start = int(i);
        if (c == "end" || c == "t_end" || c == "end_time" || c == "stop") col_end = int(i);
      }
      if (col_start < 0 || col_end < 0) {
        return Status::Error(where + ": header must name the start and end columns (got '" + t +
                             "')");
      }
      have_header = true;
      continue;
    }
    const int need = std::max({col_name, col_start, col_end});
    if (static_cast<int>(cells.size()) <= need) {
      return Status::Error(where + ": expected at least " + std::to_string(need + 1) + " columns");
    }
    Operation op;
    op.name = col_name >= 0 ? cells[col_name] : "op" + std::to_string(operations->size());
    try {
      size_t used = 0;
      op.start = std::stod(cells[col_start], &used);
      if (used != cells[col_start].size()) throw std::invalid_argument("trailing");
      op.end = std::stod(cells[col_end], &used);
      if (used != cells[col_end].size()) throw std::invalid_argument("trailing");
    } catch (const std::exception&) {
      return Status::Error(where + ": start/end must be numbers (seconds)");
    }
    if (!std::isfinite(op.start) || !std::isfinite(op.end) || op.end < op.start) {
      return Status::Error(where + ": operation '" + op.name + "' needs finite start <= end");
    }
    operations->push_back(op);
  }
  if (!have_header) return Status::Error(path + ": empty (no header row)");
  return Status::Ok();
}

Status EvaluatePoses(const PoseEvaluationOptions& options, const std::vector<EvalPose>& estimate,
                     const std::vector<EvalPose>& ground_truth,
                     const std::vector<Operation>& operations, PoseEvaluation* evaluation) {
  *evaluation = PoseEvaluation();
  std::string error;
  if (!options.Check(&error)) return Status::Error(error);
  if (ground_truth.empty()) return Status::Error("ground truth has no poses");
  for (const auto* set : {&estimate, &ground_truth}) {
    for (const EvalPose& p : *set) {
      if (!std::isfinite(p.timestamp) || !p.T.matrix().allFinite()) {
        return Status::Error(std::string(set == &estimate ? "estimate" : "ground truth") +
                             ": non-finite pose at timestamp " + std::to_string(p.timestamp));
      }
    }
  }
  std::vector<EvalPose> est = estimate, gt = ground_truth;
  auto by_time = [](const EvalPose& a, const EvalPose& b) { return a.timestamp < b.timestamp; };
  std::sort(est.begin(), est.end(), by_time);
  std::sort(gt.begin(), gt.end(), by_time);
  const Operation whole{"sequence", gt.front().timestamp, gt.back().timestamp};
  evaluation->sequence = EvaluateSpan(options, est, gt, whole);
  for (const Operation& op : operations) {
    evaluation->operations.push_back(EvaluateSpan(options, est, gt, op));
  }
  return Status::Ok();
}

Status WriteEvaluationPlots(const PoseEvaluation& evaluation, const std::string& prefix,
                            std::vector<std::string>* paths) {
  KERF_RETURN_IF_ERROR(PlotSpan(evaluation.sequence, prefix, paths));
  for (const OperationEvaluation& op : evaluation.operations) {
    KERF_RETURN_IF_ERROR(PlotSpan(op, prefix, paths));
  }
  return Status::Ok();
}

}  // namespace kerf
