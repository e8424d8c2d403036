#include "server/core/tum_trajectory.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "server/core/atomic_file.h"

namespace kerf {
namespace {

constexpr const char* kColumns[7] = {"tx", "ty", "tz", "qx", "qy", "qz", "qw"};

bool ParseDouble(const std::string& token, double* value) {
  if (token.empty()) return false;
  char* end = nullptr;
  errno = 0;
  *value = std::strtod(token.c_str(), &end);
  return end == token.c_str() + token.size() && errno != ERANGE && std::isfinite(*value);
}

std::string FormatTimestamp(double t) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.9f", t);
  return buffer;
}

std::vector<std::string> SplitCsvRow(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

}  // namespace

std::string FormatTumLine(const TumPose& pose) {
  const Eigen::Vector3d t = pose.T.translation();
  const std::array<double, 4> q = QuaternionXYZW(pose.T);
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), "%.9f %.9f %.9f %.9f %.9f %.9f %.9f %.9f", pose.timestamp,
                t.x(), t.y(), t.z(), q[0], q[1], q[2], q[3]);
  return buffer;
}

Status ParseTumLine(const std::string& line, const std::string& where, TumPose* pose) {
  std::istringstream in(line);
  std::vector<std::string> tokens;
  std::string token;
  while (in >> token) tokens.push_back(token);
  if (tokens.size() < 8) {
    return Status::Error(where + ": expected 8 columns 'timestamp tx ty tz qx qy qz qw', got " +
                         std::to_string(tokens.size()));
  }
  double v[8];
  for (int i = 0; i < 8; ++i) {
    if (!ParseDouble(tokens[i], &v[i])) {
      return Status::Error(where + ": column " + std::to_string(i + 1) + " (" +
                           (i == 0 ? "timestamp" : kColumns[i - 1]) +
                           ") is not a finite number: '" + tokens[i] + "'");
    }
  }
  const double norm = std::sqrt(v[4] * v[4] + v[5] * v[5] + v[6] * v[6] + v[7] * v[7]);
  if (norm < 1e-6) return Status::Error(where + ": quaternion (qx qy qz qw) has zero length");
  pose->timestamp = v[0];
  pose->T = RigidFromTranslationQuaternionXYZW(Eigen::Vector3d(v[1], v[2], v[3]),
                                               {v[4], v[5], v[6], v[7]});
  pose->extra.assign(tokens.begin() + 8, tokens.end());
  return Status::Ok();
}

Status ReadTumTrajectory(const std::string& path, std::vector<TumPose>* poses) {
  std::ifstream in(path);
  if (!in) return Status::Error(path + ": cannot open TUM trajectory");
  std::vector<TumPose> result;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    TumPose pose;
    KERF_RETURN_IF_ERROR(ParseTumLine(line, path + ":" + std::to_string(line_number), &pose));
    result.push_back(std::move(pose));
  }
  if (in.bad()) return Status::Error(path + ": read error");
  *poses = std::move(result);
  return Status::Ok();
}

std::string TumSidecarPath(const std::string& tum_path) {
  const std::filesystem::path p(tum_path);
  if (p.extension() == ".tum") {
    return (p.parent_path() / (p.stem().string() + ".frames.csv")).string();
  }
  return tum_path + ".frames.csv";
}

Status WriteTumTrajectory(const std::string& path, const std::vector<TumPose>& poses,
                          const std::vector<std::string>& header,
                          const std::vector<std::string>& extra_columns) {
  if (!extra_columns.empty()) {
    std::string csv = "timestamp";
    for (const std::string& c : extra_columns) csv += "," + c;
    csv += "\n";
    for (const TumPose& pose : poses) {
      if (pose.extra.size() != extra_columns.size()) {
        return Status::Error(path + ": a pose at " + FormatTimestamp(pose.timestamp) + " has " +
                             std::to_string(pose.extra.size()) + " extra values for " +
                             std::to_string(extra_columns.size()) + " columns");
      }
      csv += FormatTimestamp(pose.timestamp);
      for (const std::string& e : pose.extra) csv += "," + e;
      csv += "\n";
    }
    KERF_RETURN_IF_ERROR(WriteFileAtomically(TumSidecarPath(path), csv));
  }
  std::string contents;
  for (const std::string& h : header) contents += "# " + h + "\n";
  if (!extra_columns.empty()) {
    contents +=
        "# per-pose extras: " + std::filesystem::path(TumSidecarPath(path)).filename().string() +
        "\n";
  }
  for (const TumPose& pose : poses) contents += FormatTumLine(pose) + "\n";
  return WriteFileAtomically(path, contents);
}

Status ReadTumSidecar(const std::string& tum_path, std::vector<TumPose>* poses,
                      std::vector<std::string>* columns, bool* found) {
  const std::string path = TumSidecarPath(tum_path);
  *found = false;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return Status::Ok();
  std::ifstream in(path);
  if (!in) return Status::Error(path + ": cannot open");
  std::string line;
  int line_number = 0;
  std::vector<std::string> names;
  size_t row = 0;
  std::vector<std::vector<std::string>> extras;
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const std::vector<std::string> cells = SplitCsvRow(line);
    const std::string where = path + ":" + std::to_string(line_number);
    if (names.empty()) {
      if (cells.empty() || cells[0] != "timestamp") {
        return Status::Error(where + ": the header must start with 'timestamp'");
      }
      names.assign(cells.begin() + 1, cells.end());
      continue;
    }
    if (cells.size() != names.size() + 1) {
      return Status::Error(where + ": expected " + std::to_string(names.size() + 1) +
                           " values, got " + std::to_string(cells.size()));
    }
    if (row >= poses->size()) {
      return Status::Error(where + ": more rows than " + tum_path + " has poses (" +
                           std::to_string(poses->size()) + ")");
    }
    double t = 0;
    if (!ParseDouble(cells[0], &t) || std::abs(t - (*poses)[row].timestamp) > 1e-6) {
      return Status::Error(where + ": timestamp " + cells[0] + " is not the one of pose " +
                           std::to_string(row + 1) + " in " + tum_path + " (" +
                           FormatTimestamp((*poses)[row].timestamp) + ")");
    }
    extras.emplace_back(cells.begin() + 1, cells.end());
    ++row;
  }
  if (names.empty()) return Status::Error(path + ": empty (no header)");
  if (row != poses->size()) {
    return Status::Error(path + ": has " + std::to_string(row) + " rows but " + tum_path + " has " +
                         std::to_string(poses->size()) + " poses");
  }
  for (size_t i = 0; i < extras.size(); ++i) (*poses)[i].extra = std::move(extras[i]);
  if (columns != nullptr) *columns = std::move(names);
  *found = true;
  return Status::Ok();
}

}  // namespace kerf
