// kerfd: the Kerf pose server. Reads its YAML configuration, serves every
// configured tool over DDS until SIGINT/SIGTERM, then shuts down cleanly.
// systemd: Type=notify (READY=1 once serving, STOPPING=1 on shutdown).
#include <systemd/sd-daemon.h>

#include <pthread.h>
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <map>

#include "server/core/calibration_io.h"
#include "server/reconstruct/beam_reconstruction.h"
#include "server/reconstruct/reconstruct_io.h"
#include "server/record/bag_image_source.h"
#include "server/record/server_recorder.h"
#include "server/service/beam_catalog.h"
#include "server/service/engine/image_pipeline.h"
#include "server/service/engine/mapping_engine.h"
#include "server/service/kerfd_config.h"
#include "server/service/kerfd_config_check.h"
#include "server/service/log.h"
#include "server/service/pose_service.h"
#include "server/service/tool_factory.h"
#include "server/web/store_tags.h"
#include "server/web/web_server.h"
#include "tools/synth/synthetic_image_source.h"

namespace {

using namespace kerf::service;

// The mesh of a freshly mapped beam. Stripes are stuck on the faces a carpenter
// can reach; the bottom (on the trestles) and the end grain usually carry no
// tags, so those sides are closed at the outermost tag and reported as
// inferred in the version's report.
kerf::Status ReconstructMappedBeam(const kerf::BeamMap& map, kerf::TriangleMesh* mesh,
                                   std::string* report_json) {
  std::vector<kerf::TagQuad> tags;
  tags.reserve(map.markers.size());
  for (const kerf::MapMarker& m : map.markers) tags.push_back(kerf::TagQuad{m.id, m.corners});
  kerf::BeamReconstructionOptions options;
  options.allow_inferred_sides = true;
  kerf::BeamReconstruction result;
  const kerf::Status s = kerf::ReconstructBeam(options, tags, &result);
  *report_json = kerf::ReconstructionReportJson(result, s, map.beam_id, tags.size());
  if (s.ok()) *mesh = result.mesh;
  return s;
}

int Run(int argc, char** argv) {
  // Signals are taken by sigwait() on this thread only, from the start (a
  // SIGTERM during start-up still shuts down cleanly); every other thread
  // (DDS, tools) inherits the blocked mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  CLI::App app{"kerfd: the Kerf pose server (tool poses and beam meshes over DDS)"};
  std::string config_path;
  bool check_only = false;
  double run_for_s = 0.0;
  app.add_option("-c,--config", config_path, "configuration file (see deploy/kerfd.yaml)")
      ->required();
  bool no_probe = false;
  app.add_flag("--check-config", check_only,
               "validate the configuration (the checks of a start, then every source opened "
               "once and its first frame read) and exit: 0 OK, 2 not");
  app.add_flag("--no-probe", no_probe,
               "with --check-config: do not open the sources (systemd's ExecStartPre: a camera "
               "plugged in after boot is retried by the running kerfd)");
  app.add_option("--run-for", run_for_s, "stop after this many seconds (tests, benchmarks)")
      ->check(CLI::NonNegativeNumber);
  app.set_version_flag("--version", KERF_VERSION);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  KerfdConfig config;
  kerf::Status s = LoadKerfdConfig(config_path, &config);
  // The same checks at start and with --check-config: files and folders the
  // configuration names (kerfd_config_check.h).
  if (s.ok()) s = CheckKerfdConfigFiles(config, config_path);
  if (!s.ok()) {
    std::fprintf(stderr, "kerfd: %s\n", s.message().c_str());
    return 2;
  }
  Logger logger(LogLevelFromName(config.log_level));
  auto log = [&logger](int level, const std::string& m) { logger.Log(level, m); };

  // `source: synthetic:SCENE.json` renders the synthetic workshop on the fly.
  s = kerf::synth::RegisterSyntheticImageSource();
  if (!s.ok()) logger.Log(4, s.message());
  // `source: bag:SESSION:TOOL` replays a recording's frames.
  s = kerf::record::RegisterBagImageSource();
  if (!s.ok()) logger.Log(4, s.message());

  // Image sources: the marker tracker against the store's maps. Each image
  // tool can also map beams into the store (mapping_engine.h), with the mesh
  // reconstructed on the mapping worker.
  const std::string store_root = config.store;
  MappingEngineOptions mapping_options;
  mapping_options.store_root = store_root;
  mapping_options.log = log;
  mapping_options.keypoints = config.mapping_keypoints;
  mapping_options.reconstruct = ReconstructMappedBeam;
  const ThreadPriority mapping_priority{config.mapping_nice, true, 0};
  mapping_options.worker_priority = mapping_priority;
  mapping_options.queue_frames = static_cast<size_t>(config.mapping_queue);
  auto mapping = std::make_shared<MappingEngine>(mapping_options);
  std::map<std::string, kerf::Camera> cameras;  // image tools (the web view's AR)
  auto images = [&store_root, &mapping, &logger, &cameras](const ToolConfig& t,
                                                           ToolSpec* spec) -> kerf::Status {
    if (t.calibration.empty())
      return kerf::Status::Error("calibration: missing (image sources need one)");
    if (store_root.empty())
      return kerf::Status::Error("store: missing (the tracker needs the beam maps)");
    kerf::Camera camera;
    kerf::CalibrationSource calibration;
    KERF_RETURN_IF_ERROR(kerf::ReadCalibration(t.calibration, &camera, &calibration));
    logger.Log(6, "tool " + t.tool_id + ": " + kerf::DescribeCalibration(camera, calibration));
    mapping->AddTool(t.tool_id, MappingTool{camera, t.family, t.tag_size});
    cameras[t.tool_id] = camera;
    spec->source = MakeImageFrameSource(t.source, t.fps, t.preload);
    // A preloaded replay loops from memory: no pause at its end (a file that
    // ended is otherwise reopened after reopen_delay_s).
    if (t.preload) spec->session.reopen_delay_s = 0.0;
    return MakeImageTracker(store_root, camera, t.family, &spec->tracker);
  };
  std::vector<ToolSpec> specs;
  for (const ToolConfig& t : config.tools) {
    ToolSpec spec;
    s = MakeToolSpec(t, &spec, images);
    if (!s.ok()) {
      logger.Log(3, config_path + ": " + s.message());
      return 2;
    }
    spec.session.priority.nice = config.tool_nice;
    spec.session.priority.realtime = config.tool_realtime;
    specs.push_back(std::move(spec));
  }
  if (check_only) {
    // Beyond the start's checks: every source opened once, its first frame read.
    for (size_t i = 0; i < specs.size() && !no_probe; ++i) {
      std::string note;
      s = ProbeToolSource(specs[i].source.get(), &note);
      const std::string where =
          config_path + ": tools[" + std::to_string(i) + "] (" + config.tools[i].tool_id + ")";
      if (!s.ok()) {
        std::fprintf(stderr, "kerfd: %s: %s\n", where.c_str(), s.message().c_str());
        return 2;
      }
      if (!note.empty())
        std::fprintf(stderr, "kerfd: %s: warning: %s\n", where.c_str(), note.c_str());
    }
    std::printf("%s: OK (%zu tools%s)\n", config_path.c_str(), config.tools.size(),
                no_probe ? ", sources not opened" : ", every source opened");
    return 0;
  }

  if (!config.dds_config.empty()) {
    setenv("CYCLONEDDS_URI", ("file://" + config.dds_config).c_str(), 1);
  }

  auto catalog = std::make_shared<InMemoryBeamCatalog>();
  if (!config.store.empty()) {
    if (std::filesystem::is_directory(config.store)) {
      // A MapStore (catalog.sqlite + versioned maps), else a folder of PLY meshes.
      const bool map_store =
          std::filesystem::exists(std::filesystem::path(config.store) / "catalog.sqlite");
      s = map_store ? LoadMapStore(config.store, catalog.get())
                    : LoadMeshFolder(config.store, catalog.get());
      if (!s.ok()) {
        logger.Log(3, s.message());
        return 1;
      }
    } else {
      logger.Log(4, "store " + config.store + " does not exist: starting with no beams");
    }
  }

  PoseServiceOptions options;
  options.dds.domain_id = config.domain;
  options.dds.server_id = config.server_id;
  options.dds.ros2 = config.ros2;
  options.status_period_s = config.status_period_s;
  options.version = KERF_VERSION;
  options.mapping_priority = mapping_priority;
  // Without a store or image tools there is nothing to map with: mapping
  // requests then get REPLY_NOT_AVAILABLE with a message saying so.
  PoseService service(options, catalog, mapping->num_tools() > 0 ? mapping : nullptr, log);
  for (ToolSpec& spec : specs) {
    s = service.AddTool(std::move(spec));
    if (!s.ok()) {
      logger.Log(3, s.message());
      return 2;
    }
  }
  // The workshop screen (`web:`), bound before the service starts so a busy
  // port stops kerfd at once.
  std::unique_ptr<kerf::web::WebServer> web;
  if (config.web.enabled) {
    kerf::web::WebBackend backend;
    backend.handle = [&service](const RequestMsg& r) { return service.Handle(r); };
    backend.beams = [&catalog] { return catalog->List(); };
    backend.tags = [store_root](const std::string& beam, uint32_t version,
                                std::vector<kerf::web::TagCorners>* tags) {
      return kerf::web::LoadStoreTags(store_root, beam, version, tags);
    };
    s = kerf::web::WebServer::Create(config.web, {config.server_id, KERF_VERSION},
                                     std::move(backend), log, &web);
    if (!s.ok()) {
      logger.Log(3, config_path + ": " + s.message());
      return 2;
    }
    for (const ToolConfig& t : config.tools) {
      const auto cam = cameras.find(t.tool_id);
      web->AddTool(t.tool_id,
                   cam == cameras.end() ? std::nullopt : std::optional<kerf::Camera>(cam->second));
    }
    service.AddObserver(web.get());
    s = web->Start();
    if (!s.ok()) {
      logger.Log(3, s.message());
      return 1;
    }
  }
  // `record:`: the session into a ROS 2 bag (server/record/server_recorder.h).
  std::unique_ptr<kerf::record::ServerRecorder> recorder;
  if (config.record.enabled) {
    kerf::record::ServerRecorderOptions ro;
    ro.config = config.record;
    ro.server_id = config.server_id;
    ro.domain_id = config.domain;
    ro.cameras = cameras;
    s = kerf::record::ServerRecorder::Start(ro, &recorder);
    if (!s.ok()) {
      logger.Log(3, config_path + ": " + s.message());
      return 1;
    }
    service.SetSampleTap(recorder->Tap());
    service.AddObserver(recorder.get());
    logger.Log(6, "recording to " + recorder->folder());
  }
  s = service.Start();
  if (!s.ok()) {
    logger.Log(3, s.message());
    return 1;
  }
  sd_notifyf(0, "READY=1\nSTATUS=serving %zu tools", config.tools.size());

  int sig = 0;
  if (run_for_s > 0) {
    timespec timeout{};
    timeout.tv_sec = static_cast<time_t>(run_for_s);
    timeout.tv_nsec = static_cast<long>((run_for_s - timeout.tv_sec) * 1e9);
    sig = sigtimedwait(&signals, nullptr, &timeout);
  } else {
    sigwait(&signals, &sig);
  }
  logger.Log(6, sig > 0 ? std::string("signal ") + strsignal(sig) + ": shutting down"
                        : std::string("run time over: shutting down"));
  sd_notify(0, "STOPPING=1");
  if (web) web->Stop();  // first: its requests call into the service
  service.Stop();
  if (recorder) {
    s = recorder->Stop();
    const kerf::record::RecorderStats st = recorder->Stats();
    logger.Log(s.ok() && st.error.empty() ? 6 : 4,
               "recording " + recorder->folder() + ": " + std::to_string(st.written) +
                   " messages, " + std::to_string(st.bytes / 1000000) + " MB, " +
                   std::to_string(st.dropped) + " dropped, " + std::to_string(st.write_failures) +
                   " lost to write errors" + (s.ok() ? "" : ": " + s.message()));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kerfd: fatal: %s\n", e.what());
    return 1;
  }
}
