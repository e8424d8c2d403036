// `kerf request KIND ...`: sends one request to a running kerfd and prints
// the reply — the request API from a shell script (the demo uses it to map a
// beam and relocalize tools). Exit 0 on an OK reply, 1 on an error reply or
// no server, 2 on bad usage.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "client-sdk/client.h"
#include "tools/kerf/commands.h"

namespace kerf::cli {

int RunRequest(int argc, char** argv) {
  CLI::App app{
      "Send one request to a running kerfd and print the reply.\n"
      "  list-beams | relocalize --tool T [--beam B|auto] | start-mapping --tool T --beam B |\n"
      "  finish-mapping --tool T | get-mesh --beam B"};
  std::string kind, tool, beam = "auto";
  int domain = -1;
  double wait_s = 10.0, timeout_s = -1.0;
  bool json = false;
  bool replace = false;
  app.add_option("kind", kind, "list-beams, relocalize, start-mapping, finish-mapping, get-mesh")
      ->required()
      ->check(CLI::IsMember(
          {"list-beams", "relocalize", "start-mapping", "finish-mapping", "get-mesh"}));
  app.add_option("--tool", tool, "tool id (relocalize, start-mapping, finish-mapping)");
  app.add_option("--beam", beam, "beam id, or auto for relocalize")->capture_default_str();
  app.add_option("--domain", domain, "DDS domain id (default: CYCLONEDDS_URI's)");
  app.add_option("--wait", wait_s, "seconds to wait for a server")->capture_default_str();
  app.add_option("--timeout", timeout_s,
                 "seconds to wait for the reply (default: 5, finish-mapping 180)");
  app.add_flag("--json", json, "print the reply as JSON");
  app.add_flag("--replace", replace,
               "finish-mapping: make the new version current even when it is worse than the "
               "current one (by default only when at least as good: tags, coverage, mesh, "
               "residuals; the reply says which happened and why)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  const bool needs_tool =
      kind == "relocalize" || kind == "start-mapping" || kind == "finish-mapping";
  if (needs_tool && tool.empty()) {
    std::fprintf(stderr, "kerf request %s: --tool is required\n", kind.c_str());
    return 2;
  }
  if ((kind == "start-mapping" || kind == "get-mesh") && (beam.empty() || beam == "auto")) {
    std::fprintf(stderr, "kerf request %s: --beam BEAM_ID is required\n", kind.c_str());
    return 2;
  }

  client::ClientOptions options;
  options.domain_id = domain;
  std::string error;
  auto client = client::Client::Create(options, &error);
  if (!client) {
    std::fprintf(stderr, "kerf request: cannot join the DDS domain: %s\n", error.c_str());
    return 1;
  }
  if (!client->WaitForServer(wait_s)) {
    std::fprintf(stderr, "kerf request: no kerfd server on DDS domain %d within %.0f s\n", domain,
                 wait_s);
    return 1;
  }
  std::future<client::RequestResult> reply;
  if (kind == "list-beams") reply = client->ListBeams(timeout_s);
  if (kind == "relocalize") reply = client->Relocalize(tool, beam, timeout_s);
  if (kind == "start-mapping") reply = client->StartMapping(tool, beam, timeout_s);
  if (kind == "finish-mapping") reply = client->FinishMapping(tool, timeout_s, replace);
  if (kind == "get-mesh") reply = client->GetMesh(beam, timeout_s);
  const client::RequestResult r = reply.get();

  if (json) {
    nlohmann::json out = {{"request", kind},
                          {"ok", r.ok},
                          {"code", client::ReplyCodeName(r.code)},
                          {"message", r.message},
                          {"beam_id", r.beam_id},
                          {"map_version", r.map_version},
                          {"mesh_error", r.mesh_error}};
    if (kind == "finish-mapping" && r.ok) {
      auto quality = [](const client::RequestResult::Quality& q) {
        return nlohmann::json{
            {"tags", q.tags},
            {"residual_rms_px",
             q.residual_rms_px >= 0 ? nlohmann::json(q.residual_rms_px) : nlohmann::json()},
            {"reconstructed", q.reconstructed}};
      };
      out["made_current"] = r.made_current;
      out["current_version"] = r.current_version;
      out["current_reason"] = r.current_reason;
      out["quality"] = quality(r.quality);
      out["previous_quality"] = quality(r.previous_quality);
      out["coverage"] = r.coverage;
    }
    nlohmann::json beams = nlohmann::json::array();
    for (const client::BeamInfo& b : r.beams) {
      beams.push_back({{"beam_id", b.beam_id},
                       {"map_version", b.map_version},
                       {"family", b.family},
                       {"tag_size", b.tag_size},
                       {"markers", b.num_markers},
                       {"triangles", b.num_triangles}});
    }
    out["beams"] = beams;
    std::printf("%s\n", out.dump().c_str());
  } else {
    std::printf("%s: %s%s%s", kind.c_str(), client::ReplyCodeName(r.code),
                r.message.empty() ? "" : " - ", r.message.c_str());
    if (!r.beam_id.empty()) std::printf(" (beam %s v%u)", r.beam_id.c_str(), r.map_version);
    std::printf("\n");
    if (kind == "finish-mapping" && r.ok) {
      std::printf("  %s: current is v%u%s\n", r.beam_id.c_str(), r.current_version,
                  r.made_current ? " (the new version)" : " (the new version was kept as history)");
    }
    for (const client::BeamInfo& b : r.beams) {
      std::printf("  %-16s v%-3u %-10s %4u markers %6u triangles\n", b.beam_id.c_str(),
                  b.map_version, b.family.c_str(), b.num_markers, b.num_triangles);
    }
  }
  return r.ok ? 0 : 1;
}

}  // namespace kerf::cli
