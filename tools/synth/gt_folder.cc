#include "tools/synth/gt_folder.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "mapstore/beam_map.h"
#include "server/core/calibration_io.h"

namespace kerf::synth {
namespace {

namespace fs = std::filesystem;

Status ReadMarkersJson(const std::string& path, GtFolder* folder) {
  std::ifstream in(path);
  nlohmann::json j;
  try {
    in >> j;
    folder->family = j.at("family").get<std::string>();
    folder->tag_size = j.at("size").get<double>();
    for (const auto& m : j.at("markers")) {
      MapMarker marker;
      marker.id = m.at("id").get<int>();
      for (int k = 0; k < 4; ++k) {
        const auto& c = m.at("corners").at(k);
        marker.corners[k] = Eigen::Vector3d(c.at(0), c.at(1), c.at(2));
      }
      marker.T_beam_marker = MarkerPoseFromCorners(marker.corners);
      folder->markers.push_back(marker);
    }
  } catch (const std::exception& e) {
    return Status::Error(path + ": " + e.what());
  }
  return Status::Ok();
}

Status ReadMarkersYaml(const std::string& path, GtFolder* folder) {
  try {
    cv::FileStorage fs(path, cv::FileStorage::READ);
    if (!fs.isOpened()) return Status::Error(path + ": cannot open");
    fs["family"] >> folder->family;
    fs["size"] >> folder->tag_size;
    const cv::FileNode markers = fs["markers"];
    if (!markers.isSeq()) return Status::Error(path + ": 'markers' is not a list");
    int index = 0;
    for (const cv::FileNode& m : markers) {
      MapMarker marker;
      marker.id = static_cast<int>(m["id"]);
      const cv::FileNode corners = m["corners"];
      if (!corners.isSeq() || corners.size() != 4) {
        return Status::Error(path + ": marker " + std::to_string(index) + ": need 4 corners");
      }
      for (int k = 0; k < 4; ++k) {
        const cv::FileNode c = corners[k];
        marker.corners[k] = Eigen::Vector3d(static_cast<double>(c[0]), static_cast<double>(c[1]),
                                            static_cast<double>(c[2]));
      }
      marker.T_beam_marker = MarkerPoseFromCorners(marker.corners);
      folder->markers.push_back(marker);
      ++index;
    }
  } catch (const cv::Exception& e) {
    return Status::Error(path + ": " + e.what());
  }
  return Status::Ok();
}

Status ReadCornersJsonl(const std::string& path, GtFolder* folder) {
  std::ifstream in(path);
  if (!in) return Status::Error(path + ": cannot open");
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty()) continue;
    try {
      const nlohmann::json j = nlohmann::json::parse(line);
      GtFrame frame;
      frame.frame = j.at("frame").get<int64_t>();
      frame.timestamp = j.value("timestamp", -1.0);
      // Kerf writes `tags` with `visible`, the independent renderer `markers`
      // with `visible_fraction`.
      const bool kerf = j.contains("tags");
      for (const auto& t : j.at(kerf ? "tags" : "markers")) {
        GtTag tag;
        tag.id = t.at("id").get<int>();
        for (int k = 0; k < 4; ++k) {
          tag.corners[k] = Eigen::Vector2d(t.at("corners").at(k).at(0).get<double>(),
                                           t.at("corners").at(k).at(1).get<double>());
        }
        tag.visible = t.value(kerf ? "visible" : "visible_fraction", 1.0);
        frame.tags.push_back(tag);
      }
      folder->frames.push_back(std::move(frame));
    } catch (const std::exception& e) {
      return Status::Error(path + ":" + std::to_string(line_number) + ": " + e.what());
    }
  }
  return Status::Ok();
}

}  // namespace

Rigid3d MarkerPoseFromCorners(const std::array<Eigen::Vector3d, 4>& c) {
  return kerf::MarkerPoseFromCorners(c);
}

std::string GtFolder::FramePath(int64_t frame) const {
  char name[32];
  std::snprintf(name, sizeof(name), "%06lld", static_cast<long long>(frame));
  return (fs::path(dir) / "frames" / (name + frame_extension)).string();
}

const MapMarker* GtFolder::Marker(int id) const {
  for (const MapMarker& m : markers) {
    if (m.id == id) return &m;
  }
  return nullptr;
}

Status ReadGtFolder(const std::string& dir, GtFolder* folder) {
  *folder = GtFolder();
  folder->dir = dir;
  KERF_RETURN_IF_ERROR(ReadCalibration((fs::path(dir) / "calib.yml").string(), &folder->camera));
  const fs::path json = fs::path(dir) / "gt_markers.json";
  if (fs::exists(json)) {
    KERF_RETURN_IF_ERROR(ReadMarkersJson(json.string(), folder));
  } else {
    KERF_RETURN_IF_ERROR(ReadMarkersYaml((fs::path(dir) / "gt_markers.yml").string(), folder));
  }
  KERF_RETURN_IF_ERROR(ReadCornersJsonl((fs::path(dir) / "gt_corners.jsonl").string(), folder));
  if (folder->frames.empty()) return Status::Error(dir + "/gt_corners.jsonl: no frames");
  for (const char* ext : {".png", ".jpg"}) {
    folder->frame_extension = ext;
    if (fs::exists(folder->FramePath(folder->frames.front().frame))) return Status::Ok();
  }
  folder->frame_extension.clear();  // ground truth only (kerf synth --no-images)
  return Status::Ok();
}

}  // namespace kerf::synth
