// kerf-web-fixture: what the web tests and the web benchmark need besides
// kerfd itself.
//   render OUT [--frames N]   the synthetic workshop: the jointed beam's
//       drill and saw cameras (OUT/drill, OUT/saw: frames/, calib.yml,
//       ground truth) and a map store (OUT/store) holding the beam's ground
//       truth map and mesh as beam "demo-beam" version 1.
//   dds-mesh --domain D --beam B   the beam's mesh as a DDS client gets it
//       (kerf/beam_mesh), as JSON: counts and coordinate sums, the reference
//       the browser's mesh is compared with.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "client-sdk/client.h"
#include "mapstore/store/map_store.h"
#include "tools/synth/ground_truth_map.h"
#include "tools/synth/scene.h"
#include "tools/synth/scene_renderer.h"
#include "tools/synth/sequence.h"

namespace {

int Render(const std::string& out, int frames) {
  namespace fs = std::filesystem;
  kerf::BeamMap map;
  for (const auto& [tool, scene_name] :
       {std::pair<std::string, std::string>{"drill", "workshop-joint-drill"},
        std::pair<std::string, std::string>{"saw", "workshop-joint-saw"}}) {
    kerf::synth::Scene scene;
    kerf::Status s = kerf::synth::BuiltinScene(scene_name, &scene);
    kerf::synth::SequenceOptions options;
    options.max_frames = frames;
    if (s.ok()) s = kerf::synth::WriteSequence(scene, (fs::path(out) / tool).string(), options, {});
    if (!s.ok()) {
      std::fprintf(stderr, "kerf-web-fixture: %s: %s\n", scene_name.c_str(), s.message().c_str());
      return 1;
    }
    if (tool == "drill") {
      kerf::synth::SceneRenderer renderer;
      s = renderer.Init(scene);
      if (!s.ok()) {
        std::fprintf(stderr, "kerf-web-fixture: %s\n", s.message().c_str());
        return 1;
      }
      map = kerf::synth::GroundTruthBeamMap(renderer);
    }
  }
  std::unique_ptr<kerf::MapStore> store;
  kerf::Status s = kerf::MapStore::Open((fs::path(out) / "store").string(), {}, &store);
  kerf::AddVersionRequest request;
  request.map = map;
  request.mesh_path = (fs::path(out) / "drill" / "gt_mesh.ply").string();
  request.tool = "kerf-web-fixture";
  request.note = "ground truth of the synthetic workshop's jointed beam";
  kerf::AddVersionResult result;
  if (s.ok()) s = store->AddVersion("demo-beam", request, &result);
  if (!s.ok()) {
    std::fprintf(stderr, "kerf-web-fixture: store: %s\n", s.message().c_str());
    return 1;
  }
  std::printf("%s\n", nlohmann::json{{"store", (fs::path(out) / "store").string()},
                                     {"beam_id", "demo-beam"},
                                     {"version", result.version},
                                     {"markers", map.markers.size()},
                                     {"frames", frames}}
                          .dump()
                          .c_str());
  return 0;
}

int DdsMesh(int domain, const std::string& beam, double wait_s, const std::string& out) {
  kerf::ClientOptions options;
  options.domain_id = domain;
  std::string error;
  auto client = kerf::Client::Create(options, &error);
  if (!client) {
    std::fprintf(stderr, "kerf-web-fixture: %s\n", error.c_str());
    return 1;
  }
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s);
  std::optional<kerf::client::BeamMesh> mesh;
  while (!(mesh = client->Mesh(beam)) && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (!mesh) {
    std::fprintf(stderr, "kerf-web-fixture: no mesh of '%s' on domain %d within %.0f s\n",
                 beam.c_str(), domain, wait_s);
    return 1;
  }
  double sum[3] = {0, 0, 0};
  for (size_t i = 0; i < mesh->vertices.size(); ++i) sum[i % 3] += mesh->vertices[i];
  uint64_t index_sum = 0;
  for (uint32_t t : mesh->triangles) index_sum += t;
  if (!out.empty()) {
    std::ofstream f(out);
    f << nlohmann::json{{"vertices", mesh->vertices}, {"triangles", mesh->triangles}}.dump();
    if (!f) {
      std::fprintf(stderr, "kerf-web-fixture: cannot write %s\n", out.c_str());
      return 1;
    }
  }
  std::printf("%s\n", nlohmann::json{{"beam_id", beam},
                                     {"map_version", mesh->map_version},
                                     {"num_vertices", mesh->vertices.size() / 3},
                                     {"num_triangles", mesh->triangles.size() / 3},
                                     {"vertex_sum", {sum[0], sum[1], sum[2]}},
                                     {"index_sum", index_sum}}
                          .dump()
                          .c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"kerf-web-fixture: the synthetic workshop and DDS references for the web tests"};
  app.require_subcommand(1);
  std::string out, beam = "demo-beam";
  int frames = 30, domain = -1;
  double wait_s = 20;
  CLI::App* render = app.add_subcommand("render", "render the workshop and fill a map store");
  render->add_option("out", out, "output folder")->required();
  render->add_option("--frames", frames, "frames per tool camera")->check(CLI::Range(1, 240));
  CLI::App* mesh = app.add_subcommand("dds-mesh", "print the beam's DDS mesh as JSON");
  mesh->add_option("--domain", domain, "DDS domain");
  mesh->add_option("--beam", beam, "beam id");
  mesh->add_option("--wait", wait_s, "seconds to wait for the mesh");
  std::string mesh_out;
  mesh->add_option("--out", mesh_out, "also write the vertices and triangles (JSON)");
  CLI11_PARSE(app, argc, argv);
  if (*render) return Render(out, frames);
  return DdsMesh(domain, beam, wait_s, mesh_out);
}
