// kerf-monitor: a thin Kerf client that draws what kerfd publishes - the beam's
// outer contours (from kerf/beam_mesh) in a 3D view from a virtual camera,
// with every tool camera as a frustum at its pose (kerf/tool_pose). Headless
// by default: writes PNG frames and/or a video; a window only with --show
// when DISPLAY is set (and OpenCV's highgui was found at build time).
//
//   kerf-monitor --domain 77 --duration 10 --video monitor.mp4 --last monitor.png
//
// --view FILE writes the virtual camera (intrinsics, T_beam_view) and, per
// written frame, the tool poses drawn, as JSON: enough to re-project the
// picture independently (the monitor's test does).
//
// Stages: ParseMonitorOptions -> RunMonitor: connect and wait for the beam's
// mesh (WaitForBeamMesh), fit the view, then per frame update the mesh if a
// new version arrived (ShownBeam), collect the tools (ToolMarks), draw and
// write (FrameWriters); at the end the last frame and the view JSON.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

#include "client-sdk/client.h"
#include "monitor_view.h"

#ifdef KERF_MONITOR_HIGHGUI
#include <opencv2/highgui.hpp>
#endif

namespace {

using namespace kerf;

struct MonitorOptions {
  int domain = -1;  // DDS domain (-1: CYCLONEDDS_URI's)
  int width = 960, height = 540;
  double duration = 10.0, fps = 15.0, wait = 15.0;  // seconds, frames/s, seconds
  std::string tool;                                 // only this tool ("" = every tool heard)
  std::string beam;  // the beam to show ("" = the one the tools track)
  std::string png_dir, video, last, view_path;
  bool show = false;
};

// Parses argv; returns -1 to go on, else the exit code (--help, bad input).
int ParseMonitorOptions(int argc, char** argv, MonitorOptions* o) {
  CLI::App app{"kerf-monitor: beam contours and tool cameras in a 3D view, from kerfd over DDS"};
  app.add_option("--domain", o->domain, "DDS domain (default: CYCLONEDDS_URI's)");
  app.add_option("--tool", o->tool, "only this tool (default: every tool heard)");
  app.add_option("--beam", o->beam, "the beam to show (default: the one the tools track)");
  app.add_option("--duration", o->duration, "seconds to run")->check(CLI::PositiveNumber);
  app.add_option("--fps", o->fps, "frames drawn per second")->check(CLI::PositiveNumber);
  app.add_option("--wait", o->wait, "seconds to wait for the server and a mesh");
  app.add_option("--width", o->width, "picture width, pixels")->check(CLI::Range(64, 4096));
  app.add_option("--height", o->height, "picture height, pixels")->check(CLI::Range(64, 4096));
  app.add_option("--png", o->png_dir, "write every frame as DIR/frame_NNNNN.png");
  app.add_option("--video", o->video, "write the frames as a video (.mp4, .avi)");
  app.add_option("--last", o->last, "write the last frame as this PNG");
  app.add_option("--view", o->view_path, "write the virtual camera and the drawn poses (JSON)");
  app.add_flag("--show", o->show, "also show a window (needs DISPLAY)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (o->png_dir.empty() && o->video.empty() && o->last.empty() && !o->show) {
    std::fprintf(stderr, "kerf-monitor: nothing to write: give --png, --video, --last or --show\n");
    return 2;
  }
  if (o->show && !std::getenv("DISPLAY")) {
    std::fprintf(stderr, "kerf-monitor: --show: no DISPLAY, writing files only\n");
    o->show = false;
  }
#ifndef KERF_MONITOR_HIGHGUI
  if (o->show) {
    std::fprintf(stderr,
                 "kerf-monitor: --show: built without OpenCV highgui, writing files only\n");
    o->show = false;
  }
#endif
  return -1;
}

TriangleMesh ToMesh(const client::BeamMesh& m) {
  TriangleMesh mesh;
  for (size_t i = 0; i + 2 < m.vertices.size(); i += 3) {
    mesh.vertices.emplace_back(m.vertices[i], m.vertices[i + 1], m.vertices[i + 2]);
  }
  for (size_t i = 0; i + 2 < m.triangles.size(); i += 3) {
    mesh.triangles.push_back({static_cast<int>(m.triangles[i]),
                              static_cast<int>(m.triangles[i + 1]),
                              static_cast<int>(m.triangles[i + 2])});
  }
  return mesh;
}

Rigid3d PoseOf(const client::ToolPose& p) {
  return RigidFromTranslationQuaternionXYZW(
      Eigen::Vector3d(p.position[0], p.position[1], p.position[2]), p.orientation);
}

nlohmann::json PoseJson(const Rigid3d& T) {
  const Eigen::Vector3d t = T.translation();
  const std::array<double, 4> q = QuaternionXYZW(T);
  return {{"position", {t.x(), t.y(), t.z()}}, {"orientation", {q[0], q[1], q[2], q[3]}}};
}

bool Wanted(const MonitorOptions& o, const client::ToolPose& p) {
  return o.tool.empty() || p.tool_id == o.tool;
}

// The beam (given, or the one the first tracking tool refers to) and its
// mesh, which arrives on kerf/beam_mesh (TRANSIENT_LOCAL: already there for
// a late joiner). Fails after `o.wait` seconds.
bool WaitForBeamMesh(const Client& client, const MonitorOptions& o, std::string* beam,
                     std::optional<client::BeamMesh>* mesh) {
  const auto t_wait = std::chrono::steady_clock::now() + std::chrono::duration<double>(o.wait);
  while (std::chrono::steady_clock::now() < t_wait) {
    if (beam->empty()) {
      for (const std::string& id : client.Tools()) {
        auto p = client.Latest(id);
        if (p && Wanted(o, *p) && !p->beam_id.empty() && p->beam_id != "auto") *beam = p->beam_id;
      }
    }
    if (!beam->empty() && (*mesh = client.Mesh(*beam))) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::fprintf(
      stderr, "kerf-monitor: %s within %.0f s\n",
      beam->empty() ? "no tool tracks a beam" : ("no mesh of beam '" + *beam + "'").c_str(),
      o.wait);
  return false;
}

// The mesh drawn and the newest version heard of. A version stored without a
// mesh (its reconstruction failed) publishes an empty one: the last mesh stays
// drawn, and the title says so.
struct ShownBeam {
  TriangleMesh mesh;
  MeshContours contours;
  uint32_t drawn_version = 0;
  uint32_t seen_version = 0;

  explicit ShownBeam(const client::BeamMesh& m)
      : mesh(ToMesh(m)),
        contours(ComputeMeshContours(mesh)),
        drawn_version(m.map_version),
        seen_version(m.map_version) {}
  // A newer version heard of: drawn when it has a mesh.
  void Update(const client::BeamMesh& m) {
    seen_version = m.map_version;
    if (m.triangles.empty()) return;
    mesh = ToMesh(m);
    drawn_version = m.map_version;
    contours = ComputeMeshContours(mesh);
  }
  std::string Title(const std::string& beam, size_t tools) const {
    std::string title = "beam " + beam + " v" + std::to_string(drawn_version);
    if (seen_version != drawn_version || mesh.triangles.empty()) {
      title += " (v" + std::to_string(seen_version) + " has no mesh)";
    }
    return title + "  " + std::to_string(tools) + " tools  (kerf-monitor)";
  }
};

// The latest pose of every wanted tool on `beam`, as drawn; their poses go to
// `tools_json` for --view.
std::vector<monitor::ToolMark> ToolMarks(const Client& client, const MonitorOptions& o,
                                         const std::string& beam, nlohmann::json* tools_json) {
  std::vector<monitor::ToolMark> marks;
  for (const std::string& id : client.Tools()) {
    auto p = client.Latest(id);
    if (!p || !Wanted(o, *p) || p->beam_id != beam) continue;
    monitor::ToolMark mark;
    mark.T_beam_camera = PoseOf(*p);
    mark.tracked = p->state == client::TrackingState::kOk;
    char label[160];
    std::snprintf(label, sizeof label, "%s %s %u tags %.1f ms", id.c_str(), ToString(p->state),
                  p->markers_used, (p->receive_time - p->exposure_time) * 1e3);
    mark.label = label;
    marks.push_back(mark);
    (*tools_json)[id] = PoseJson(mark.T_beam_camera);
    (*tools_json)[id]["tracked"] = mark.tracked;
  }
  return marks;
}

// Where the drawn frames go: PNGs, a video, a window.
class FrameWriters {
 public:
  explicit FrameWriters(const MonitorOptions& o) : o_(o) {}
  bool Open() {
    if (!o_.png_dir.empty()) std::filesystem::create_directories(o_.png_dir);
    if (o_.video.empty()) return true;
    const std::string ext = std::filesystem::path(o_.video).extension().string();
    const int fourcc = ext == ".avi" ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G')
                                     : cv::VideoWriter::fourcc('m', 'p', '4', 'v');
    if (!writer_.open(o_.video, fourcc, o_.fps, cv::Size(o_.width, o_.height), true)) {
      std::fprintf(stderr, "kerf-monitor: cannot write the video %s\n", o_.video.c_str());
      return false;
    }
    return true;
  }
  // False when the window was closed (Esc).
  bool Write(const cv::Mat& frame, int index) {
    if (!o_.png_dir.empty()) {
      char name[32];
      std::snprintf(name, sizeof name, "frame_%05d.png", index);
      cv::imwrite((std::filesystem::path(o_.png_dir) / name).string(), frame);
    }
    if (writer_.isOpened()) writer_.write(frame);
#ifdef KERF_MONITOR_HIGHGUI
    if (o_.show) {
      cv::imshow("kerf-monitor", frame);
      if (cv::waitKey(1) == 27) return false;
    }
#endif
    return true;
  }

 private:
  const MonitorOptions& o_;
  cv::VideoWriter writer_;
};

nlohmann::json ViewJson(const monitor::View& view, const std::string& beam, uint32_t version,
                        nlohmann::json frames) {
  const Camera& c = view.camera;
  return {{"beam_id", beam},
          {"map_version", version},
          {"width", c.width},
          {"height", c.height},
          {"fx", c.fx()},
          {"fy", c.fy()},
          {"cx", c.cx()},
          {"cy", c.cy()},
          {"T_beam_view", PoseJson(view.T_beam_view)},
          {"frames", std::move(frames)}};
}

int RunMonitor(MonitorOptions o) {
  ClientOptions options;
  options.domain_id = o.domain;
  std::string error;
  auto client = Client::Create(options, &error);
  if (!client) {
    std::fprintf(stderr, "kerf-monitor: %s\n", error.c_str());
    return 1;
  }
  if (!client->WaitForServer(o.wait)) {
    std::fprintf(stderr, "kerf-monitor: no kerfd on DDS domain %d within %.0f s\n", o.domain,
                 o.wait);
    return 1;
  }
  std::string beam = o.beam;
  std::optional<client::BeamMesh> mesh;
  if (!WaitForBeamMesh(*client, o, &beam, &mesh)) return 1;
  ShownBeam shown(*mesh);
  if (shown.mesh.triangles.empty()) {
    std::fprintf(stderr, "kerf-monitor: beam %s v%u has no mesh: drawing the tool cameras only\n",
                 beam.c_str(), shown.drawn_version);
  }

  std::vector<Eigen::Vector3d> tool_positions;
  for (const std::string& id : client->Tools()) {
    auto p = client->Latest(id);
    if (p && Wanted(o, *p) && p->beam_id == beam && p->state == client::TrackingState::kOk) {
      tool_positions.push_back(PoseOf(*p).translation());
    }
  }
  const monitor::View view = monitor::FitView(shown.mesh, tool_positions, o.width, o.height);
  const monitor::DrawStyle style;
  FrameWriters writers(o);
  if (!writers.Open()) return 1;

  nlohmann::json frames_json = nlohmann::json::array();
  cv::Mat frame;
  int written = 0;
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0;; ++i) {
    const auto due = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                 std::chrono::duration<double>(i / o.fps));
    if (due - start > std::chrono::duration<double>(o.duration)) break;
    std::this_thread::sleep_until(due);
    if (auto m = client->Mesh(beam); m && m->map_version != shown.seen_version) shown.Update(*m);
    nlohmann::json tools_json = nlohmann::json::object();
    const std::vector<monitor::ToolMark> marks = ToolMarks(*client, o, beam, &tools_json);
    frame =
        monitor::DrawFrame(style, view, &shown.contours, marks, shown.Title(beam, marks.size()));
    if (!writers.Write(frame, written)) break;
    frames_json.push_back({{"index", written}, {"tools", tools_json}});
    ++written;
  }
  if (!o.last.empty() && !frame.empty() && !cv::imwrite(o.last, frame)) {
    std::fprintf(stderr, "kerf-monitor: cannot write %s\n", o.last.c_str());
    return 1;
  }
  if (!o.view_path.empty()) {
    std::ofstream(o.view_path)
        << ViewJson(view, beam, shown.drawn_version, std::move(frames_json)).dump(1) << "\n";
  }
  std::printf("kerf-monitor: %d frames of beam %s v%u (%zu contour edges)%s%s%s%s\n", written,
              beam.c_str(), shown.drawn_version, shown.contours.edges.size(),
              o.video.empty() ? "" : " -> ", o.video.c_str(), o.last.empty() ? "" : ", last frame ",
              o.last.c_str());
  return written > 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    MonitorOptions options;
    if (const int exit_code = ParseMonitorOptions(argc, argv, &options); exit_code >= 0) {
      return exit_code;
    }
    return RunMonitor(std::move(options));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kerf-monitor: fatal: %s\n", e.what());
    return 1;
  }
}
