// kerf._offline: what users do with Kerf's files in notebooks, through the
// same C++ code the command line uses — .kmap maps (mapstore/map_file.h),
// calibration files (server/core/calibration_io.h), TUM trajectories and
// their sidecars (server/core/tum_trajectory.h) and `kerf eval poses`
// (server/slam/pose_evaluation.h). Errors raise ValueError with the
// library's message (it names the file and the field).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "mapstore/map_file.h"
#include "server/core/calibration_io.h"
#include "server/core/tum_trajectory.h"
#include "server/tracking/pose_evaluation.h"

namespace py = pybind11;

namespace {

void Check(const kerf::Status& s) {
  if (!s.ok()) throw py::value_error(s.message());
}

py::array_t<double> Matrix4(const kerf::Rigid3d& T) {
  py::array_t<double> m({4, 4});
  auto r = m.mutable_unchecked<2>();
  const Eigen::Matrix4d M = T.matrix();
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) r(i, j) = M(i, j);
  }
  return m;
}

kerf::Rigid3d RigidFrom(const double* m, const std::string& what) {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) R(i, j) = m[i * 4 + j];
    t(i) = m[i * 4 + 3];
  }
  if (!R.allFinite() || !t.allFinite()) throw py::value_error(what + " is not finite");
  if ((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0) {
    throw py::value_error(what + " is not a rigid transform (rotation part not orthonormal)");
  }
  kerf::Rigid3d T = kerf::Rigid3d::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}

struct PyCamera {
  kerf::Camera camera;
  kerf::CalibrationSource source;
};

py::array_t<double> CameraMatrix(const kerf::Camera& c) {
  py::array_t<double> K({3, 3});
  auto k = K.mutable_unchecked<2>();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) k(i, j) = 0.0;
  }
  k(0, 0) = c.fx();
  k(1, 1) = c.fy();
  k(0, 2) = c.cx();
  k(1, 2) = c.cy();
  k(2, 2) = 1.0;
  return K;
}

py::dict StatsDict(const kerf::ErrorStats& s) {
  py::dict d;
  d["count"] = s.count;
  d["mean"] = s.mean;
  d["std"] = s.std;
  d["median"] = s.median;
  d["q1"] = s.q1;
  d["q3"] = s.q3;
  d["iqr"] = s.iqr;
  d["max"] = s.max;
  d["rmse"] = s.rmse;
  return d;
}

// The same keys as `kerf eval poses --json`, plus per-frame arrays.
py::dict SpanDict(const kerf::OperationEvaluation& e) {
  py::dict d;
  d["name"] = e.name;
  d["start"] = e.start;
  d["end"] = e.end;
  d["gt_frames"] = e.gt_frames;
  d["tracked_frames"] = e.tracked_frames;
  d["alignment_frames"] = e.alignment_frames;
  d["aligned"] = e.aligned;
  d["T_gt_est"] = Matrix4(e.T_gt_est);
  d["position_error_mm"] = StatsDict(e.position_mm);
  d["rotation_error_deg"] = StatsDict(e.rotation_deg);
  d["tags_per_frame"] = StatsDict(e.tags);
  d["coverage_percent"] = e.coverage_percent;
  d["cfv_percent"] = std::vector<double>(e.cfv_percent.begin(), e.cfv_percent.end());
  const size_t n = e.frames.size();
  py::array_t<double> t(n), pos(n), rot(n);
  py::array_t<bool> tracked(n);
  py::array_t<int> tags(n);
  for (size_t i = 0; i < n; ++i) {
    const kerf::FrameError& f = e.frames[i];
    t.mutable_data()[i] = f.timestamp;
    tracked.mutable_data()[i] = f.tracked;
    pos.mutable_data()[i] = f.tracked ? f.position_mm : std::nan("");
    rot.mutable_data()[i] = f.tracked ? f.rotation_deg : std::nan("");
    tags.mutable_data()[i] = f.tags;
  }
  py::dict frames;
  frames["timestamp"] = t;
  frames["tracked"] = tracked;
  frames["position_error_mm"] = pos;
  frames["rotation_error_deg"] = rot;
  frames["tags"] = tags;
  d["frames"] = frames;
  return d;
}

py::dict ReadTum(const std::string& path) {
  std::vector<kerf::TumPose> poses;
  Check(kerf::ReadTumTrajectory(path, &poses));
  std::vector<std::string> columns;
  bool found = false;
  bool legacy = false;
  for (const auto& p : poses) legacy = legacy || !p.extra.empty();
  if (!legacy) Check(kerf::ReadTumSidecar(path, &poses, &columns, &found));
  if (legacy) columns = {"markers_used", "rms_px", "state"};  // Kerf's 11-column layout
  const size_t n = poses.size();
  py::array_t<double> t(n), positions({n, size_t{3}}), quaternions({n, size_t{4}}),
      T({n, size_t{4}, size_t{4}});
  for (size_t i = 0; i < n; ++i) {
    t.mutable_data()[i] = poses[i].timestamp;
    const Eigen::Vector3d p = poses[i].T.translation();
    const auto q = kerf::QuaternionXYZW(poses[i].T);
    const Eigen::Matrix4d M = poses[i].T.matrix();
    for (int k = 0; k < 3; ++k) positions.mutable_data()[i * 3 + k] = p(k);
    for (int k = 0; k < 4; ++k) quaternions.mutable_data()[i * 4 + k] = q[k];
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) T.mutable_data()[i * 16 + r * 4 + c] = M(r, c);
    }
  }
  py::dict extras;
  for (size_t c = 0; c < columns.size(); ++c) {
    py::list values;
    for (const auto& p : poses)
      values.append(c < p.extra.size() ? py::str(p.extra[c]) : py::str(""));
    extras[py::str(columns[c])] = values;
  }
  py::dict d;
  d["timestamps"] = t;
  d["positions"] = positions;
  d["quaternions"] = quaternions;
  d["T"] = T;
  d["extras"] = extras;
  d["sidecar"] = found ? py::object(py::str(kerf::TumSidecarPath(path))) : py::none();
  return d;
}

void WriteTum(const std::string& path,
              py::array_t<double, py::array::c_style | py::array::forcecast> t,
              py::array_t<double, py::array::c_style | py::array::forcecast> T,
              const std::map<std::string, std::vector<std::string>>& extras,
              const std::vector<std::string>& header) {
  if (t.ndim() != 1) throw py::value_error("timestamps must be a 1-D array");
  const size_t n = static_cast<size_t>(t.shape(0));
  if (T.ndim() != 3 || static_cast<size_t>(T.shape(0)) != n || T.shape(1) != 4 || T.shape(2) != 4) {
    throw py::value_error("T must be an (N, 4, 4) array with N = len(timestamps)");
  }
  std::vector<kerf::TumPose> poses(n);
  std::vector<std::string> columns;
  for (const auto& [name, values] : extras) {
    if (values.size() != n) {
      throw py::value_error("extras['" + name + "'] has " + std::to_string(values.size()) +
                            " values for " + std::to_string(n) + " poses");
    }
    columns.push_back(name);
  }
  for (size_t i = 0; i < n; ++i) {
    poses[i].timestamp = t.data()[i];
    poses[i].T = RigidFrom(T.data() + i * 16, "T[" + std::to_string(i) + "]");
    for (const std::string& c : columns) poses[i].extra.push_back(extras.at(c)[i]);
  }
  Check(kerf::WriteTumTrajectory(path, poses, header, columns));
}

}  // namespace

PYBIND11_MODULE(_offline, m) {
  m.doc() = "Kerf's file formats and evaluation (C++); use the `kerf` package.";
  m.attr("MAP_FORMAT_VERSION") = py::make_tuple(kerf::kMapFormatMajor, kerf::kMapFormatMinor);

  py::class_<PyCamera>(m, "Camera", "A camera model read from a calibration file.")
      .def_property_readonly(
          "model", [](const PyCamera& c) { return std::string(ToString(c.camera.model)); })
      .def_property_readonly("width", [](const PyCamera& c) { return c.camera.width; })
      .def_property_readonly("height", [](const PyCamera& c) { return c.camera.height; })
      .def_property_readonly("K", [](const PyCamera& c) { return CameraMatrix(c.camera); })
      .def_property_readonly("distortion",
                             [](const PyCamera& c) {
                               return std::vector<double>(
                                   c.camera.params.begin() + 4,
                                   c.camera.params.begin() + 4 + c.camera.num_distortion);
                             })
      .def_property_readonly("convention", [](const PyCamera& c) { return c.source.convention; })
      .def_property_readonly("notes", [](const PyCamera& c) { return c.source.notes; })
      .def_property_readonly(
          "description",
          [](const PyCamera& c) { return kerf::DescribeCalibration(c.camera, c.source); })
      .def(
          "project",
          [](const PyCamera& c, py::array_t<double, py::array::c_style | py::array::forcecast> p) {
            if (p.ndim() != 2 || p.shape(1) != 3) throw py::value_error("points must be (N, 3)");
            const size_t n = static_cast<size_t>(p.shape(0));
            py::array_t<double> out({n, size_t{2}});
            for (size_t i = 0; i < n; ++i) {
              Eigen::Vector2d px;
              const Eigen::Vector3d q(p.data()[i * 3], p.data()[i * 3 + 1], p.data()[i * 3 + 2]);
              if (!c.camera.Project(q, &px)) px.setConstant(std::nan(""));
              out.mutable_data()[i * 2] = px.x();
              out.mutable_data()[i * 2 + 1] = px.y();
            }
            return out;
          },
          "Pixels of camera-frame points (NaN where the model does not project)")
      .def("__repr__", [](const PyCamera& c) {
        return "<kerf.Camera " + kerf::DescribeCameraModel(c.camera) + ">";
      });
  m.def(
      "read_calibration",
      [](const std::string& path) {
        PyCamera c;
        Check(kerf::ReadCalibration(path, &c.camera, &c.source));
        return c;
      },
      py::arg("path"));

  py::class_<kerf::BeamMap>(m, "Map", "A beam map (.kmap): markers in the beam frame, metres.")
      .def(py::init<>())
      .def_readwrite("beam_id", &kerf::BeamMap::beam_id)
      .def_readwrite("family", &kerf::BeamMap::family)
      .def_readwrite("tag_size", &kerf::BeamMap::tag_size)
      .def_readonly("software_version", &kerf::BeamMap::software_version)
      .def_readonly("created_unix", &kerf::BeamMap::created_unix)
      .def_property_readonly("marker_ids",
                             [](const kerf::BeamMap& b) {
                               py::array_t<int> ids(b.markers.size());
                               for (size_t i = 0; i < b.markers.size(); ++i)
                                 ids.mutable_data()[i] = b.markers[i].id;
                               return ids;
                             })
      .def_property_readonly("T_beam_marker",
                             [](const kerf::BeamMap& b) {
                               const size_t n = b.markers.size();
                               py::array_t<double> T({n, size_t{4}, size_t{4}});
                               for (size_t i = 0; i < n; ++i) {
                                 const Eigen::Matrix4d M = b.markers[i].T_beam_marker.matrix();
                                 for (int r = 0; r < 4; ++r)
                                   for (int c = 0; c < 4; ++c)
                                     T.mutable_data()[i * 16 + r * 4 + c] = M(r, c);
                               }
                               return T;
                             })
      .def_property_readonly(
          "corners",
          [](const kerf::BeamMap& b) {
            const size_t n = b.markers.size();
            py::array_t<double> C({n, size_t{4}, size_t{3}});
            for (size_t i = 0; i < n; ++i)
              for (int k = 0; k < 4; ++k)
                for (int d = 0; d < 3; ++d)
                  C.mutable_data()[i * 12 + k * 3 + d] = b.markers[i].corners[k](d);
            return C;
          },
          "(N, 4, 3): corners TL, TR, BR, BL in the beam frame")
      .def_property_readonly("keyframe_count",
                             [](const kerf::BeamMap& b) { return b.keyframes.size(); })
      .def_property_readonly("keyframe_poses",
                             [](const kerf::BeamMap& b) {
                               const size_t n = b.keyframes.size();
                               py::array_t<double> T({n, size_t{4}, size_t{4}});
                               for (size_t i = 0; i < n; ++i) {
                                 const Eigen::Matrix4d M = b.keyframes[i].T_beam_camera.matrix();
                                 for (int r = 0; r < 4; ++r)
                                   for (int c = 0; c < 4; ++c)
                                     T.mutable_data()[i * 16 + r * 4 + c] = M(r, c);
                               }
                               return T;
                             })
      .def(
          "set_markers",
          [](kerf::BeamMap& b, py::array_t<int, py::array::c_style | py::array::forcecast> ids,
             py::array_t<double, py::array::c_style | py::array::forcecast> T) {
            if (ids.ndim() != 1) throw py::value_error("ids must be a 1-D array");
            const size_t n = static_cast<size_t>(ids.shape(0));
            if (T.ndim() != 3 || static_cast<size_t>(T.shape(0)) != n || T.shape(1) != 4 ||
                T.shape(2) != 4) {
              throw py::value_error("T_beam_marker must be (N, 4, 4) with N = len(ids)");
            }
            std::vector<kerf::MapMarker> markers(n);
            for (size_t i = 0; i < n; ++i) {
              markers[i].id = ids.data()[i];
              markers[i].T_beam_marker =
                  RigidFrom(T.data() + i * 16, "T_beam_marker[" + std::to_string(i) + "]");
              markers[i].corners = kerf::MarkerCorners(markers[i].T_beam_marker, b.tag_size);
            }
            b.markers = std::move(markers);
          },
          py::arg("ids"), py::arg("T_beam_marker"),
          "Replaces the markers (corners follow from the poses and tag_size).")
      .def("__repr__", [](const kerf::BeamMap& b) {
        return "<kerf.Map " + b.beam_id + " " + b.family + " " + std::to_string(b.markers.size()) +
               " markers, " + std::to_string(b.keyframes.size()) + " keyframes>";
      });
  m.def(
      "read_map",
      [](const std::string& path) {
        kerf::BeamMap map;
        Check(kerf::ReadMapFile(path, &map));
        return map;
      },
      py::arg("path"));
  m.def(
      "write_map",
      [](const std::string& path, const kerf::BeamMap& map) {
        Check(kerf::ValidateBeamMap(map).WithContext(path));
        Check(kerf::WriteMapFile(path, map));
      },
      py::arg("path"), py::arg("map"));

  m.def("read_tum", &ReadTum, py::arg("path"));
  m.def("write_tum", &WriteTum, py::arg("path"), py::arg("timestamps"), py::arg("T"),
        py::arg("extras") = std::map<std::string, std::vector<std::string>>{},
        py::arg("header") = std::vector<std::string>{});
  m.def("tum_sidecar_path", &kerf::TumSidecarPath);

  m.def(
      "eval_poses",
      [](const std::string& est_path, const std::string& gt_path, const std::string& ops_path,
         bool align, bool centres_only, double max_dt, int align_min_tags,
         const std::string& plots_prefix) {
        kerf::PoseEvaluationOptions options;
        options.align = align;
        options.alignment_uses_orientation = !centres_only;
        options.max_time_difference_s = max_dt;
        options.alignment_min_tags_exclusive = align_min_tags;
        std::string error;
        if (!options.Check(&error)) throw py::value_error(error);
        std::vector<kerf::EvalPose> est, gt;
        std::vector<kerf::Operation> ops;
        Check(kerf::ReadEvalPoses(est_path, &est));
        Check(kerf::ReadEvalPoses(gt_path, &gt));
        if (!ops_path.empty()) Check(kerf::ReadOperationsCsv(ops_path, &ops));
        kerf::PoseEvaluation evaluation;
        Check(kerf::EvaluatePoses(options, est, gt, ops, &evaluation).WithContext(gt_path));
        std::vector<std::string> plots;
        if (!plots_prefix.empty()) Check(WriteEvaluationPlots(evaluation, plots_prefix, &plots));
        py::dict d;
        d["estimate"] = est_path;
        d["ground_truth"] = gt_path;
        d["aligned"] = align;
        d["sequence"] = SpanDict(evaluation.sequence);
        py::list operations;
        for (const auto& op : evaluation.operations) operations.append(SpanDict(op));
        d["operations"] = operations;
        d["plots"] = plots;
        return d;
      },
      py::arg("est"), py::arg("gt"), py::arg("ops") = "", py::arg("align") = true,
      py::arg("centres_only") = false, py::arg("max_dt") = 0.005, py::arg("align_min_tags") = 3,
      py::arg("plots") = "");
}
