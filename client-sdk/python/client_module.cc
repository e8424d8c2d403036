// kerf._client: the C++ client SDK (client-sdk/client.h) for Python.
//
// Threading: DDS delivers poses and meshes on its receive threads. Those
// threads never take the GIL: each subscription is a bounded C++ queue the
// DDS callback pushes into (dropping the oldest entry when full and counting
// it); Python pops from it with the GIL released while it waits. Callbacks
// (kerf.Client.on_pose) run on a Python thread that drains such a queue, so
// a slow Python callback delays only itself, never the DDS thread or other
// subscribers.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>

#include "client-sdk/client.h"

namespace py = pybind11;
using kerf::client::BeamInfo;
using kerf::client::BeamMesh;
using kerf::client::RequestResult;
using kerf::client::ServerStatus;
using kerf::client::ToolPose;
using kerf::client::ToolStatus;

namespace {

// A bounded FIFO filled from DDS threads and drained from Python.
template <typename T>
class Subscription {
 public:
  explicit Subscription(size_t capacity) : capacity_(capacity < 1 ? 1 : capacity) {}

  void Push(const T& value) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (closed_) return;
      if (queue_.size() >= capacity_) {
        queue_.pop_front();
        ++dropped_;
      }
      queue_.push_back(value);
    }
    cv_.notify_one();
  }
  // Waits up to timeout_s (< 0: forever) with the GIL released; nullopt on
  // timeout or when closed and empty.
  std::optional<T> Pop(double timeout_s) {
    py::gil_scoped_release release;
    std::unique_lock<std::mutex> lock(mutex_);
    auto ready = [this] { return !queue_.empty() || closed_; };
    if (timeout_s < 0) {
      cv_.wait(lock, ready);
    } else {
      cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), ready);
    }
    if (queue_.empty()) return std::nullopt;
    T value = std::move(queue_.front());
    queue_.pop_front();
    return value;
  }
  void Close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
    }
    cv_.notify_all();
  }
  bool closed() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return closed_ && queue_.empty();
  }
  uint64_t dropped() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return dropped_;
  }
  size_t pending() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return queue_.size();
  }

 private:
  const size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<T> queue_;
  bool closed_ = false;
  uint64_t dropped_ = 0;
};

using PoseSubscription = Subscription<ToolPose>;
using MeshSubscription = Subscription<BeamMesh>;

// The C++ client plus the subscriptions it feeds; subscriptions outlive
// their registration (RemoveCallback before the queue is released).
class PyClient {
 public:
  PyClient(int32_t domain_id, const std::string& client_id, double request_timeout_s,
           double finish_mapping_timeout_s, double max_extrapolation_s) {
    kerf::ClientOptions options;
    options.domain_id = domain_id;
    options.client_id = client_id;
    options.request_timeout_s = request_timeout_s;
    options.finish_mapping_timeout_s = finish_mapping_timeout_s;
    options.max_extrapolation_s = max_extrapolation_s;
    std::string error;
    client_ = kerf::Client::Create(options, &error);
    if (!client_) throw std::runtime_error("kerf.Client: cannot join the DDS domain: " + error);
  }
  ~PyClient() { Close(); }

  void Close() {
    py::gil_scoped_release release;  // DDS threads may be waiting for nothing of ours
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& [id, sub] : pose_subs_) {
      if (client_) client_->RemoveCallback(id);
      sub->Close();
    }
    for (auto& [id, sub] : mesh_subs_) {
      if (client_) client_->RemoveCallback(id);
      sub->Close();
    }
    pose_subs_.clear();
    mesh_subs_.clear();
    client_.reset();
  }

  kerf::Client& client() const {
    if (!client_) throw std::runtime_error("kerf.Client is closed");
    return *client_;
  }

  std::shared_ptr<PoseSubscription> SubscribePoses(const std::string& tool_id, size_t capacity) {
    auto sub = std::make_shared<PoseSubscription>(capacity);
    std::weak_ptr<PoseSubscription> weak = sub;
    const int id = client().OnPose(tool_id, [weak](const ToolPose& p) {
      if (auto s = weak.lock()) s->Push(p);
    });
    std::lock_guard<std::mutex> lock(mutex_);
    pose_subs_[id] = sub;
    return sub;
  }
  std::shared_ptr<MeshSubscription> SubscribeMeshes(size_t capacity) {
    auto sub = std::make_shared<MeshSubscription>(capacity);
    std::weak_ptr<MeshSubscription> weak = sub;
    const int id = client().OnMesh([weak](const BeamMesh& m) {
      if (auto s = weak.lock()) s->Push(m);
    });
    std::lock_guard<std::mutex> lock(mutex_);
    mesh_subs_[id] = sub;
    return sub;
  }
  // Stops feeding `sub` (a PoseSubscription or MeshSubscription) and closes it.
  void Unsubscribe(const py::object& sub) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (py::isinstance<PoseSubscription>(sub)) {
      const auto target = sub.cast<std::shared_ptr<PoseSubscription>>();
      Remove(&pose_subs_, target.get());
    } else if (py::isinstance<MeshSubscription>(sub)) {
      const auto target = sub.cast<std::shared_ptr<MeshSubscription>>();
      Remove(&mesh_subs_, target.get());
    }
  }

  RequestResult Wait(std::future<RequestResult> f) {
    py::gil_scoped_release release;
    return f.get();
  }

 private:
  template <typename Map, typename T>
  void Remove(Map* subs, const T* target) {
    for (auto it = subs->begin(); it != subs->end(); ++it) {
      if (it->second.get() != target) continue;
      if (client_) client_->RemoveCallback(it->first);
      it->second->Close();
      subs->erase(it);
      return;
    }
  }

  std::unique_ptr<kerf::Client> client_;
  std::mutex mutex_;
  std::map<int, std::shared_ptr<PoseSubscription>> pose_subs_;
  std::map<int, std::shared_ptr<MeshSubscription>> mesh_subs_;
};

py::array_t<double> Vector(const double* v, size_t n) {
  py::array_t<double> a(n);
  std::copy(v, v + n, a.mutable_data());
  return a;
}

// T_beam_camera as a 4x4 homogeneous matrix from position + quaternion xyzw.
py::array_t<double> PoseMatrix(const ToolPose& p) {
  py::array_t<double> m({4, 4});
  double* d = m.mutable_data();
  const double x = p.orientation[0], y = p.orientation[1], z = p.orientation[2],
               w = p.orientation[3];
  const double n = std::sqrt(x * x + y * y + z * z + w * w);
  const double qx = x / n, qy = y / n, qz = z / n, qw = w / n;
  const double r[9] = {
      1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw),     2 * (qx * qz + qy * qw),
      2 * (qx * qy + qz * qw),     1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw),
      2 * (qx * qz - qy * qw),     2 * (qy * qz + qx * qw),     1 - 2 * (qx * qx + qy * qy)};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) d[i * 4 + j] = r[i * 3 + j];
    d[i * 4 + 3] = p.position[i];
  }
  d[12] = d[13] = d[14] = 0.0;
  d[15] = 1.0;
  return m;
}

template <typename T>
void BindSubscription(py::module_& m, const char* name, const char* doc) {
  py::class_<Subscription<T>, std::shared_ptr<Subscription<T>>>(m, name, doc)
      .def("get", &Subscription<T>::Pop, py::arg("timeout") = -1.0,
           "The next item; None after `timeout` seconds (< 0: wait forever) or when closed.")
      .def("close", &Subscription<T>::Close)
      .def_property_readonly("closed", &Subscription<T>::closed)
      .def_property_readonly("dropped", &Subscription<T>::dropped,
                             "items dropped because the queue was full (oldest first)")
      .def_property_readonly("pending", &Subscription<T>::pending);
}

}  // namespace

PYBIND11_MODULE(_client, m) {
  m.doc() = "Kerf's C++ client SDK (client-sdk/client.h); use the `kerf` package.";
  m.def("now", &kerf::client::NowUnixSeconds, "Unix seconds (the clock poses are stamped with)");
  m.def("reply_code_name", &kerf::client::ReplyCodeName);

  py::class_<ToolPose>(m, "Pose", "One pose sample of a tool: T_beam_camera in metres.")
      .def_readonly("tool_id", &ToolPose::tool_id)
      .def_readonly("beam_id", &ToolPose::beam_id)
      .def_readonly("map_version", &ToolPose::map_version)
      .def_readonly("frame_seq", &ToolPose::frame_seq)
      .def_readonly("exposure_time", &ToolPose::exposure_time)
      .def_readonly("publish_time", &ToolPose::publish_time)
      .def_readonly("receive_time", &ToolPose::receive_time)
      .def_readonly("markers_used", &ToolPose::markers_used)
      .def_readonly("reprojection_rms_px", &ToolPose::reprojection_rms_px)
      .def_property_readonly("state",
                             [](const ToolPose& p) { return std::string(ToString(p.state)); })
      .def_property_readonly(
          "ok", [](const ToolPose& p) { return p.state == kerf::client::TrackingState::kOk; })
      .def_property_readonly("position",
                             [](const ToolPose& p) { return Vector(p.position.data(), 3); })
      .def_property_readonly(
          "quaternion", [](const ToolPose& p) { return Vector(p.orientation.data(), 4); },
          "x, y, z, w")
      .def_property_readonly("T_beam_camera", &PoseMatrix, "4x4 homogeneous, metres")
      .def_property_readonly(
          "covariance",
          [](const ToolPose& p) {
            py::array_t<double> c({6, 6});
            std::copy(p.covariance.begin(), p.covariance.end(), c.mutable_data());
            return c;
          },
          "6x6, order x y z rx ry rz (m, rad)")
      .def_property_readonly(
          "latency", [](const ToolPose& p) { return p.receive_time - p.exposure_time; },
          "exposure -> receive, seconds")
      .def("__repr__", [](const ToolPose& p) {
        char buf[256];
        std::snprintf(buf, sizeof(buf),
                      "<kerf.Pose %s beam=%s state=%s t=%.3f p=(%.4f, %.4f, %.4f) tags=%u>",
                      p.tool_id.c_str(), p.beam_id.c_str(), ToString(p.state), p.exposure_time,
                      p.position[0], p.position[1], p.position[2], p.markers_used);
        return std::string(buf);
      });

  py::class_<BeamMesh>(m, "Mesh", "A beam's mesh in its own frame (metres).")
      .def_readonly("beam_id", &BeamMesh::beam_id)
      .def_readonly("map_version", &BeamMesh::map_version)
      .def_readonly("receive_time", &BeamMesh::receive_time)
      .def_property_readonly("vertices",
                             [](const BeamMesh& b) {
                               py::array_t<float> v({b.vertices.size() / 3, size_t{3}});
                               std::copy(b.vertices.begin(), b.vertices.end(), v.mutable_data());
                               return v;
                             })
      .def_property_readonly("triangles", [](const BeamMesh& b) {
        py::array_t<uint32_t> t({b.triangles.size() / 3, size_t{3}});
        std::copy(b.triangles.begin(), b.triangles.end(), t.mutable_data());
        return t;
      });

  py::class_<BeamInfo>(m, "BeamInfo")
      .def_readonly("beam_id", &BeamInfo::beam_id)
      .def_readonly("map_version", &BeamInfo::map_version)
      .def_readonly("family", &BeamInfo::family)
      .def_readonly("tag_size", &BeamInfo::tag_size)
      .def_readonly("num_markers", &BeamInfo::num_markers)
      .def_readonly("num_vertices", &BeamInfo::num_vertices)
      .def_readonly("num_triangles", &BeamInfo::num_triangles)
      .def_readonly("updated", &BeamInfo::updated)
      .def("__repr__", [](const BeamInfo& b) {
        return "<kerf.BeamInfo " + b.beam_id + " v" + std::to_string(b.map_version) + " " +
               std::to_string(b.num_markers) + " tags>";
      });

  py::class_<ToolStatus>(m, "ToolStatus")
      .def_readonly("tool_id", &ToolStatus::tool_id)
      .def_readonly("camera", &ToolStatus::camera)
      .def_property_readonly("camera_state",
                             [](const ToolStatus& t) {
                               static const char* kNames[] = {"ok", "opening", "fault", "ended"};
                               return t.camera_state >= 0 && t.camera_state < 4
                                          ? std::string(kNames[t.camera_state])
                                          : std::to_string(t.camera_state);
                             })
      .def_readonly("camera_message", &ToolStatus::camera_message)
      .def_property_readonly("state",
                             [](const ToolStatus& t) { return std::string(ToString(t.state)); })
      .def_readonly("beam_id", &ToolStatus::beam_id)
      .def_readonly("map_version", &ToolStatus::map_version)
      .def_readonly("fps", &ToolStatus::fps)
      .def_readonly("latency_p50_ms", &ToolStatus::latency_p50_ms)
      .def_readonly("latency_p99_ms", &ToolStatus::latency_p99_ms)
      .def_readonly("frames_captured", &ToolStatus::frames_captured)
      .def_readonly("frames_published", &ToolStatus::frames_published)
      .def_readonly("frames_dropped", &ToolStatus::frames_dropped)
      .def_readonly("camera_reopens", &ToolStatus::camera_reopens);

  py::class_<ServerStatus>(m, "ServerStatus")
      .def_readonly("server_id", &ServerStatus::server_id)
      .def_readonly("version", &ServerStatus::version)
      .def_readonly("stamp", &ServerStatus::stamp)
      .def_readonly("num_beams", &ServerStatus::num_beams)
      .def_readonly("mapping_busy", &ServerStatus::mapping_busy)
      .def_readonly("tools", &ServerStatus::tools);

  py::class_<RequestResult>(m, "Reply")
      .def_readonly("ok", &RequestResult::ok)
      .def_readonly("code", &RequestResult::code)
      .def_property_readonly(
          "code_name", [](const RequestResult& r) { return kerf::client::ReplyCodeName(r.code); })
      .def_readonly("message", &RequestResult::message)
      .def_readonly("beam_id", &RequestResult::beam_id)
      .def_readonly("map_version", &RequestResult::map_version)
      .def_readonly("beams", &RequestResult::beams)
      .def_readonly("mesh_error", &RequestResult::mesh_error);

  BindSubscription<ToolPose>(m, "PoseSubscription", "Poses queued from the DDS thread.");
  BindSubscription<BeamMesh>(m, "MeshSubscription", "Meshes queued from the DDS thread.");

  py::class_<PyClient>(m, "Client")
      .def(py::init<int32_t, const std::string&, double, double, double>(),
           py::arg("domain_id") = -1, py::arg("client_id") = "", py::arg("request_timeout") = 5.0,
           py::arg("finish_mapping_timeout") = 180.0, py::arg("max_extrapolation") = 0.25)
      .def("close", &PyClient::Close)
      .def_property_readonly("client_id", [](const PyClient& c) { return c.client().client_id(); })
      .def(
          "wait_for_server",
          [](PyClient& c, double timeout) {
            py::gil_scoped_release release;
            return c.client().WaitForServer(timeout);
          },
          py::arg("timeout") = 5.0)
      .def("server_alive", [](const PyClient& c) { return c.client().ServerAlive(); })
      .def("latest", [](const PyClient& c, const std::string& t) { return c.client().Latest(t); })
      .def("predict", [](const PyClient& c, const std::string& t,
                         double time) { return c.client().Predict(t, time); })
      .def("tools", [](const PyClient& c) { return c.client().Tools(); })
      .def("mesh", [](const PyClient& c, const std::string& b) { return c.client().Mesh(b); })
      .def("mesh_ids", [](const PyClient& c) { return c.client().MeshIds(); })
      .def("beams", [](const PyClient& c) { return c.client().Beams(); })
      .def("status", [](const PyClient& c) { return c.client().Status(); })
      .def("subscribe_poses", &PyClient::SubscribePoses, py::arg("tool_id") = "",
           py::arg("capacity") = 256)
      .def("subscribe_meshes", &PyClient::SubscribeMeshes, py::arg("capacity") = 16)
      .def("unsubscribe", &PyClient::Unsubscribe)
      .def("list_beams",
           [](PyClient& c, double timeout) { return c.Wait(c.client().ListBeams(timeout)); })
      .def("relocalize",
           [](PyClient& c, const std::string& tool, const std::string& beam, double timeout) {
             return c.Wait(c.client().Relocalize(tool, beam, timeout));
           })
      .def("start_mapping",
           [](PyClient& c, const std::string& tool, const std::string& beam, double timeout) {
             return c.Wait(c.client().StartMapping(tool, beam, timeout));
           })
      .def("finish_mapping",
           [](PyClient& c, const std::string& tool, double timeout) {
             return c.Wait(c.client().FinishMapping(tool, timeout));
           })
      .def("get_mesh", [](PyClient& c, const std::string& beam,
                          double timeout) { return c.Wait(c.client().GetMesh(beam, timeout)); })
      .def("send_raw",
           [](PyClient& c, int32_t kind, const std::string& tool, const std::string& beam,
              double timeout) { return c.Wait(c.client().SendRaw(kind, tool, beam, timeout)); });
}
