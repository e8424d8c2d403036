"""Kerf for Python: a client of the kerfd pose server and Kerf's file helpers.

Live (over DDS, the C++ client SDK underneath)::

    import kerf
    with kerf.Client() as client:
        client.wait_for_server(5.0)
        client.relocalize("drill", "auto")           # raises kerf.UnknownTool, ...
        pose = client.latest("drill")                 # newest pose or None
        pose.T_beam_camera                            # 4x4 numpy, metres
        ahead = client.predict("drill", kerf.now() + 0.016)
        for pose in client.poses("drill", timeout=1.0):   # iterator (queue)
            print(pose.position, pose.covariance.diagonal())
        handle = client.on_pose(print, tool="drill")  # callback on a Python thread
        mesh = client.get_mesh("beam-12")              # numpy vertices / triangles

Offline (the same C++ code as the `kerf` command line; loaded on first use)::

    m = kerf.read_map("beam.kmap")            # m.marker_ids, m.corners, m.T_beam_marker
    cam = kerf.read_calibration("calib.yml")  # OpenCV/TSLAM, ROS camera_info, Kalibr
    traj = kerf.read_tum("poses.tum")         # + the poses.frames.csv sidecar
    result = kerf.eval_poses("poses.tum", "gt_poses.tum")

Threading: poses arrive on DDS threads, which never wait for Python: every
subscription is a bounded queue (oldest dropped when full, counted in
``dropped``); iterators and callbacks drain it on Python's side.
"""

import json as _json
import threading as _threading

from . import _client
from ._client import BeamInfo, Mesh, Pose, Reply, ServerStatus, ToolStatus, now
from ._version import VERSION as __version__, IDL_VERSION, MAP_FORMAT_VERSION

__all__ = [
    "Client", "Pose", "Mesh", "BeamInfo", "ServerStatus", "ToolStatus", "Reply", "now",
    "KerfError", "RequestError", "MalformedRequest", "UnknownTool", "UnknownBeam", "Busy",
    "RequestFailed", "NotAvailable", "RequestTimeout", "NoServer",
    "read_map", "write_map", "Map", "read_calibration", "read_tum", "write_tum",
    "read_frame_log", "eval_poses", "__version__",
]


class KerfError(Exception):
    """Base of Kerf's exceptions."""


class RequestError(KerfError):
    """A request kerfd refused or did not answer.

    ``code`` is kerf.idl's reply code (negative: failed on this side),
    ``code_name`` its name, ``field`` the request field the reply is about
    (``tool_id``, ``beam_id`` or ``request``), ``message`` the server's words.
    """

    def __init__(self, request, reply, field):
        self.request = request
        self.reply = reply
        self.code = reply.code
        self.code_name = reply.code_name
        self.field = field
        self.message = reply.message
        super().__init__(f"{request}: {field}: {reply.code_name}: {reply.message}")


class MalformedRequest(RequestError):
    """REPLY_MALFORMED: a field of the request is missing or invalid."""


class UnknownTool(RequestError):
    """REPLY_UNKNOWN_TOOL: no such tool on this server (field tool_id)."""


class UnknownBeam(RequestError):
    """REPLY_UNKNOWN_BEAM: no such beam in the store (field beam_id)."""


class Busy(RequestError):
    """REPLY_BUSY: the server is doing this already (e.g. mapping)."""


class RequestFailed(RequestError):
    """REPLY_FAILED: the request was valid but did not succeed."""


class NotAvailable(RequestError):
    """REPLY_NOT_AVAILABLE: the server cannot do this (e.g. no mapping backend)."""


class RequestTimeout(RequestError):
    """No reply before the timeout."""


class NoServer(RequestError):
    """No kerfd matched on the DDS domain before the timeout."""


_ERRORS = {1: MalformedRequest, 2: UnknownTool, 3: UnknownBeam, 4: Busy, 5: RequestFailed,
           6: NotAvailable, -1: RequestTimeout, -2: NoServer}


def _field(code, message, fields):
    if code == 2:
        return "tool_id"
    if code == 3:
        return "beam_id"
    text = (message or "").lower()
    for name in fields:
        if name.split("_")[0] in text:
            return name
    return "request"


class _Handle:
    """A callback registration: a Python thread draining one subscription."""

    def __init__(self, client, subscription, callback):
        self._client = client
        self._subscription = subscription
        self._callback = callback
        self.errors = []  # exceptions the callback raised (it keeps running)
        self._thread = _threading.Thread(target=self._run, name="kerf-callback", daemon=True)
        self._thread.start()

    def _run(self):
        while True:
            item = self._subscription.get(0.2)
            if item is None:
                if self._subscription.closed:
                    return
                continue
            try:
                self._callback(item)
            except Exception as e:  # a bad callback never stops the others
                self.errors.append(e)

    @property
    def dropped(self):
        return self._subscription.dropped

    def remove(self, timeout=1.0):
        self._client._unsubscribe(self._subscription)
        self._thread.join(timeout)


class _Stream:
    """An iterator over a subscription; ``timeout`` ends the iteration when
    nothing arrives for that long (None: wait forever)."""

    def __init__(self, client, subscription, timeout):
        self._client = client
        self._subscription = subscription
        self._timeout = timeout

    def __iter__(self):
        return self

    def __next__(self):
        item = self._subscription.get(-1.0 if self._timeout is None else self._timeout)
        if item is None:
            raise StopIteration
        return item

    def get(self, timeout=None):
        """The next item, or None after ``timeout`` seconds (None: forever)."""
        return self._subscription.get(-1.0 if timeout is None else timeout)

    @property
    def dropped(self):
        return self._subscription.dropped

    def close(self):
        self._client._unsubscribe(self._subscription)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class Client:
    """A client of kerfd on a DDS domain (domain_id -1: CYCLONEDDS_URI's)."""

    def __init__(self, domain_id=-1, client_id="", request_timeout=5.0,
                 finish_mapping_timeout=180.0, max_extrapolation=0.25):
        self._c = _client.Client(domain_id, client_id, request_timeout, finish_mapping_timeout,
                                 max_extrapolation)

    # ---- lifetime
    def close(self):
        self._c.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def client_id(self):
        return self._c.client_id

    # ---- server
    def wait_for_server(self, timeout=5.0):
        """True once a kerfd is alive and matched, False after ``timeout`` s."""
        return self._c.wait_for_server(timeout)

    def server_alive(self):
        return self._c.server_alive()

    def status(self):
        """The newest kerf/status (ServerStatus, with .tools) or None."""
        return self._c.status()

    # ---- poses
    def latest(self, tool):
        """The newest Pose of ``tool`` or None."""
        return self._c.latest(tool)

    def predict(self, tool, t):
        """Constant-velocity prediction of ``tool``'s pose at Unix time ``t``."""
        return self._c.predict(tool, t)

    def tools(self):
        return self._c.tools()

    def poses(self, tool="", timeout=None, maxsize=256):
        """An iterator over every pose of ``tool`` ("" = all tools) from now on."""
        return _Stream(self, self._c.subscribe_poses(tool, maxsize), timeout)

    def on_pose(self, callback, tool="", maxsize=256):
        """Calls ``callback(pose)`` on a Python thread for every pose; returns a
        handle with ``remove()``. The DDS thread never waits for the callback."""
        return _Handle(self, self._c.subscribe_poses(tool, maxsize), callback)

    # ---- beams and meshes
    def mesh(self, beam_id):
        """The cached Mesh of a beam (numpy vertices (N, 3), triangles (M, 3)) or None."""
        return self._c.mesh(beam_id)

    def mesh_ids(self):
        return self._c.mesh_ids()

    def beams(self):
        """BeamInfo of every beam heard on kerf/beam_info."""
        return self._c.beams()

    def meshes(self, timeout=None, maxsize=16):
        """An iterator over meshes as they arrive."""
        return _Stream(self, self._c.subscribe_meshes(maxsize), timeout)

    def on_mesh(self, callback, maxsize=16):
        return _Handle(self, self._c.subscribe_meshes(maxsize), callback)

    # ---- requests: each returns the Reply or raises a RequestError
    def _check(self, request, reply, fields):
        if reply.ok:
            return reply
        error = _ERRORS.get(reply.code, RequestError)
        raise error(request, reply, _field(reply.code, reply.message, fields))

    @staticmethod
    def _timeout(timeout):
        return -1.0 if timeout is None else float(timeout)

    def list_beams(self, timeout=None):
        reply = self._check("list_beams", self._c.list_beams(self._timeout(timeout)), [])
        return list(reply.beams)

    def relocalize(self, tool, beam="auto", timeout=None):
        reply = self._c.relocalize(tool, beam, self._timeout(timeout))
        return self._check(f"relocalize(tool_id={tool!r}, beam_id={beam!r})", reply,
                           ["tool_id", "beam_id"])

    def start_mapping(self, tool, beam, timeout=None):
        reply = self._c.start_mapping(tool, beam, self._timeout(timeout))
        return self._check(f"start_mapping(tool_id={tool!r}, beam_id={beam!r})", reply,
                           ["tool_id", "beam_id"])

    def finish_mapping(self, tool, timeout=None):
        reply = self._c.finish_mapping(tool, self._timeout(timeout))
        return self._check(f"finish_mapping(tool_id={tool!r})", reply, ["tool_id"])

    def get_mesh(self, beam, timeout=None):
        """Asks for a beam's mesh and returns it (Mesh) once it has arrived."""
        reply = self._c.get_mesh(beam, self._timeout(timeout))
        self._check(f"get_mesh(beam_id={beam!r})", reply, ["beam_id"])
        return self._c.mesh(beam)

    def send_raw(self, kind, tool="", beam="", timeout=None):
        """Any request kind, replies unchecked (for tools and tests)."""
        return self._c.send_raw(kind, tool, beam, self._timeout(timeout))

    def _unsubscribe(self, subscription):
        self._c.unsubscribe(subscription)


# ---- offline helpers (the engine libraries are loaded on first use)
def _off():
    from . import _offline  # the first call loads the engine's file code
    return _offline


def read_map(path):
    """Reads a .kmap: Map with marker_ids (N,), T_beam_marker (N, 4, 4),
    corners (N, 4, 3) in metres, beam_id, family, tag_size, keyframes."""
    return _off().read_map(str(path))


def write_map(path, beam_map):
    """Writes a Map (validated first) atomically."""
    _off().write_map(str(path), beam_map)


def new_map(beam_id, family, tag_size, ids, T_beam_marker):
    """A Map from marker poses (corners follow from the poses and tag_size)."""
    m = _off().Map()
    m.beam_id, m.family, m.tag_size = beam_id, family, tag_size
    m.set_markers(ids, T_beam_marker)
    return m


def __getattr__(name):
    if name == "Map":
        return _off().Map
    raise AttributeError(f"module 'kerf' has no attribute {name!r}")


def read_calibration(path):
    """A Camera (model, width, height, K, distortion, description) from an
    OpenCV/TSLAM YAML, ROS camera_info or Kalibr camchain file."""
    return _off().read_calibration(str(path))


def read_tum(path):
    """A TUM trajectory as numpy: timestamps (N,), positions (N, 3),
    quaternions (N, 4) x y z w, T (N, 4, 4); ``extras`` maps the sidecar's
    (or an old 11-column file's) column names to lists of strings."""
    return _off().read_tum(str(path))


def write_tum(path, timestamps, T, extras=None, header=()):
    """Writes an 8-column TUM file; ``extras`` {column: [values]} go to its
    .frames.csv sidecar."""
    _off().write_tum(str(path), timestamps, T, dict(extras or {}), list(header))


def read_frame_log(path):
    """`kerf track --frame-log` lines as a list of dicts."""
    with open(path) as f:
        return [_json.loads(line) for line in f if line.strip()]


def eval_poses(est, gt, ops=None, align=True, centres_only=False, max_dt=0.005,
               align_min_tags=3, plots=None):
    """`kerf eval poses`: the same numbers as its JSON (sequence, operations),
    plus per-frame arrays under ['sequence']['frames']."""
    return _off().eval_poses(str(est), str(gt), str(ops or ""), align, centres_only, max_dt,
                             align_min_tags, str(plots or ""))
