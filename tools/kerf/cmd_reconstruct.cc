// `kerf reconstruct`: a beam's closed mesh from the tags of a map. Parsing
// and printing only; the work is in server/reconstruct (ReconstructFile).
#include <CLI/CLI.hpp>
#include <cstdio>

#include "server/reconstruct/reconstruct_io.h"
#include "tools/kerf/cli_checks.h"
#include "tools/kerf/commands.h"

namespace kerf::cli {

int RunReconstruct(int argc, char** argv) {
  CLI::App app{
      "Reconstruct a beam's closed, oriented triangle mesh from its mapped tags (face planes\n"
      "cut exactly with CGAL, TSLAM's Algorithm 1). Fails, without writing a mesh, when the\n"
      "tags cannot define a closed solid, and says which faces are missing or inconsistent.",
      "kerf reconstruct"};
  ReconstructFileRequest request;
  BeamReconstructionOptions& o = request.options;
  app.add_option("input", request.input, "beam map (.kmap) or TSLAM marker map (.yml)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--tag-size", request.tag_size_m,
                 "tag side in metres, for TSLAM .yml maps (units of the tag side)")
      ->check(FinitePositive())
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("-o,--output", request.mesh_path, "mesh to write: .ply (binary) or .obj");
  app.add_flag("--ascii", request.ascii_ply, "write PLY as ASCII instead of binary");
  app.add_option("--report", request.report_path, "JSON report (written also on failure)");
  app.add_option("--render", request.render_path, "PNG picture of the mesh and its tags");
  app.add_option("--normal-angle", o.segmentation.normal_angle_deg,
                 "degrees: tags on one face differ by less than this")
      ->capture_default_str();
  app.add_option("--plane-distance", o.segmentation.plane_distance,
                 "metres: tags on one face lie within this of each other's plane")
      ->capture_default_str();
  app.add_option("--merge-distance", o.segmentation.merge_distance,
                 "metres: coplanar faces closer than this are merged")
      ->capture_default_str();
  app.add_option("--end-margin", o.end_margin,
                 "metres past the outermost tag where untagged ends are closed")
      ->capture_default_str();
  app.add_flag("--allow-inferred-sides", o.allow_inferred_sides,
               "close a section side without tags at the outermost tag corner (a guess)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (request.mesh_path.empty() && request.report_path.empty() && request.render_path.empty()) {
    std::fprintf(stderr,
                 "kerf reconstruct: nothing to write: give -o mesh.ply, --report or --render\n");
    return 2;
  }
  std::fprintf(stderr, "reconstructing %s ...\n", request.input.c_str());
  BeamReconstruction result;
  const Status status = ReconstructFile(request, &result);
  for (const std::string& w : result.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  if (!status.ok()) {
    std::fprintf(stderr, "kerf reconstruct: %s\n", status.message().c_str());
    return 1;
  }
  std::printf("%zu faces (%d observed, %d inferred), volume %.6f m^3, %zu triangles, %.1f ms%s%s\n",
              result.faces.size(), result.observed_faces, result.inferred_faces,
              result.check.volume, result.mesh.triangles.size(), result.seconds * 1e3,
              request.mesh_path.empty() ? "" : " -> ", request.mesh_path.c_str());
  for (const ReconstructedFace& f : result.faces) {
    if (f.inferred) std::printf("  inferred: %s\n", f.description.c_str());
  }
  return 0;
}

}  // namespace kerf::cli
