// `kerf eval poses`: the paper's fabrication metrics of an estimated
// trajectory against ground truth (server/tracking/pose_evaluation.h), as JSON and
// PNG plots. Parsing and formatting only.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "server/core/atomic_file.h"
#include "server/record/bag_poses.h"
#include "server/tracking/pose_evaluation.h"
#include "tools/kerf/commands.h"

namespace kerf::cli {
namespace {

nlohmann::json StatsJson(const ErrorStats& s) {
  return {{"count", s.count}, {"mean", s.mean}, {"std", s.std}, {"median", s.median}, {"q1", s.q1},
          {"q3", s.q3},       {"iqr", s.iqr},   {"max", s.max}, {"rmse", s.rmse}};
}

nlohmann::json SpanJson(const OperationEvaluation& e) {
  const auto q = QuaternionXYZW(e.T_gt_est);
  const Eigen::Vector3d t = e.T_gt_est.translation();
  return {{"name", e.name},
          {"start", e.start},
          {"end", e.end},
          {"gt_frames", e.gt_frames},
          {"tracked_frames", e.tracked_frames},
          {"alignment_frames", e.alignment_frames},
          {"aligned", e.aligned},
          {"T_gt_est", {{"t", {t.x(), t.y(), t.z()}}, {"q_xyzw", {q[0], q[1], q[2], q[3]}}}},
          {"position_error_mm", StatsJson(e.position_mm)},
          {"rotation_error_deg", StatsJson(e.rotation_deg)},
          {"tags_per_frame", StatsJson(e.tags)},
          {"coverage_percent", e.coverage_percent},
          {"cfv_percent", e.cfv_percent}};
}

void PrintSpan(const OperationEvaluation& e) {
  std::printf(
      "%-16s frames %5d/%-5d pos %.3f mm (std %.3f, IQR %.3f, max %.3f)  rot %.4f deg "
      "(max %.4f)  tags %.1f  CFV %.1f %.1f %.1f %.1f %.1f %%\n",
      e.name.c_str(), e.tracked_frames, e.gt_frames, e.position_mm.mean, e.position_mm.std,
      e.position_mm.iqr, e.position_mm.max, e.rotation_deg.mean, e.rotation_deg.max, e.tags.mean,
      e.cfv_percent[0], e.cfv_percent[1], e.cfv_percent[2], e.cfv_percent[3], e.cfv_percent[4]);
}

Status ReadRecordedPoses(const std::string& session_and_tool, std::vector<EvalPose>* poses) {
  std::vector<record::BagPose> recorded;
  KERF_RETURN_IF_ERROR(record::ReadBagPoses(session_and_tool, &recorded));
  poses->clear();
  for (const record::BagPose& r : recorded)
    poses->push_back(EvalPose{r.exposure_time, r.T_beam_camera, r.markers_used});
  return Status::Ok();
}

}  // namespace

int RunEvalPoses(int argc, char** argv) {
  CLI::App app{
      "Trajectory error and coverage of estimated camera poses against ground truth, as in the "
      "TSLAM paper: per operation (or the whole sequence) a rigid Umeyama alignment on frames "
      "with more than 3 tags, position error (mm) and rotation error (deg) statistics, tags per "
      "frame, and the coverage per fifth of the operation (CFV %). Writes JSON and PNG plots.",
      "kerf eval poses"};
  std::string est_path, gt_path, ops_path, json_path, plots_prefix;
  PoseEvaluationOptions options;
  bool no_align = false, no_plots = false;
  app.add_option("--est", est_path,
                 "estimated trajectory (TUM; Kerf's extra columns understood), or "
                 "bag:SESSION[:TOOL] (a recording's poses)")
      ->required();
  app.add_option("--gt", gt_path, "ground-truth trajectory (TUM)")->required();
  app.add_option("--ops", ops_path, "operations CSV: header with name,start,end (seconds)");
  app.add_option("--json", json_path, "write the metrics here (JSON)")->required();
  app.add_option("--plots", plots_prefix,
                 "prefix of the PNG plots (default: the JSON path without .json, plus '_')");
  app.add_flag("--no-plots", no_plots, "do not write PNG plots");
  app.add_flag("--no-align", no_align, "compare in the estimate's frame (no Umeyama alignment)");
  bool centres_only = false;
  app.add_flag("--align-centres-only", centres_only,
               "align on camera centres only, as the paper does (default: centres and "
               "orientations; the centres-only fit is ill-conditioned on short straight paths)");
  app.add_option("--max-dt", options.max_time_difference_s,
                 "largest timestamp difference to pair an estimate with a ground-truth pose (s)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--align-min-tags", options.alignment_min_tags_exclusive,
                 "frames with more than this many tags take part in the alignment")
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  options.align = !no_align;
  options.alignment_uses_orientation = !centres_only;
  std::vector<EvalPose> est, gt;
  std::vector<Operation> ops;
  // `--est bag:SESSION[:TOOL]`: the OK poses a recording holds.
  Status s = est_path.rfind("bag:", 0) == 0 ? ReadRecordedPoses(est_path.substr(4), &est)
                                            : ReadEvalPoses(est_path, &est);
  if (s.ok()) s = ReadEvalPoses(gt_path, &gt);
  if (s.ok() && !ops_path.empty()) s = ReadOperationsCsv(ops_path, &ops);
  PoseEvaluation evaluation;
  if (s.ok()) s = EvaluatePoses(options, est, gt, ops, &evaluation).WithContext(gt_path);
  std::vector<std::string> plots;
  if (s.ok() && !no_plots) {
    if (plots_prefix.empty()) {
      plots_prefix = json_path;
      if (plots_prefix.size() > 5 && plots_prefix.substr(plots_prefix.size() - 5) == ".json") {
        plots_prefix.resize(plots_prefix.size() - 5);
      }
      plots_prefix += "_";
    }
    s = WriteEvaluationPlots(evaluation, plots_prefix, &plots);
  }
  if (s.ok()) {
    nlohmann::json j;
    j["estimate"] = est_path;
    j["ground_truth"] = gt_path;
    j["aligned"] = options.align;
    j["alignment"] = !options.align                       ? "none"
                     : options.alignment_uses_orientation ? "rigid, centres and orientations"
                                                          : "rigid, centres (paper)";
    j["max_time_difference_s"] = options.max_time_difference_s;
    j["sequence"] = SpanJson(evaluation.sequence);
    j["operations"] = nlohmann::json::array();
    for (const auto& op : evaluation.operations) j["operations"].push_back(SpanJson(op));
    j["plots"] = plots;
    s = WriteFileAtomically(json_path, j.dump(2) + "\n");
  }
  if (!s.ok()) {
    std::fprintf(stderr, "kerf eval poses: %s\n", s.message().c_str());
    return 1;
  }
  PrintSpan(evaluation.sequence);
  for (const auto& op : evaluation.operations) PrintSpan(op);
  std::printf("wrote %s%s\n", json_path.c_str(),
              plots.empty() ? "" : (" and " + std::to_string(plots.size()) + " plots").c_str());
  return 0;
}

}  // namespace kerf::cli
