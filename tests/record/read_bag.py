#!/usr/bin/python3
"""An independent reader of Kerf's bags: Python's sqlite3 and a CDR (XCDR1)
decoder written here from the OMG CDR rules, sharing no code with Kerf.

  read_bag.py BAG            prints every message as one JSON line
  read_bag.py BAG EXPECT     compares with EXPECT (JSON written by the C++ test):
                             topics, types, counts, timestamps and contents

Exit 0 when everything matches; otherwise prints what differs and exits 1.
"""
import glob
import json
import os
import re
import sqlite3
import struct
import sys


class Cdr:
    """XCDR1 reader: primitives aligned to their size from the body start."""

    def __init__(self, data):
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise ValueError("not a plain CDR encapsulation: %r" % data[:4])
        self.e = "<" if data[1] == 1 else ">"
        self.b = data[4:]
        self.o = 0

    def _prim(self, fmt, size):
        self.o = (self.o + size - 1) // size * size
        v = struct.unpack_from(self.e + fmt, self.b, self.o)[0]
        self.o += size
        return v

    def u8(self): return self._prim("B", 1)
    def boolean(self): return self._prim("B", 1) != 0
    def i32(self): return self._prim("i", 4)
    def u32(self): return self._prim("I", 4)
    def i64(self): return self._prim("q", 8)
    def u64(self): return self._prim("Q", 8)
    def f32(self): return self._prim("f", 4)
    def f64(self): return self._prim("d", 8)

    def string(self):
        n = self.u32()
        s = self.b[self.o:self.o + n]
        if n == 0 or s[-1] != 0:
            raise ValueError("string without its NUL")
        self.o += n
        return s[:-1].decode("utf-8")

    def seq(self, item):
        return [item() for _ in range(self.u32())]

    def octets(self):
        n = self.u32()
        v = bytes(self.b[self.o:self.o + n])
        self.o += n
        return v

    def array(self, item, n):
        return [item() for _ in range(n)]


# --- the types, field by field as in idl/kerf.idl and the ROS 2 .msg files ---
def kerf_time(c): return {"sec": c.i64(), "nanosec": c.u32()}
def ros_time(c): return {"sec": c.i32(), "nanosec": c.u32()}
def header(c): return {"stamp": ros_time(c), "frame_id": c.string()}


def tool_pose(c):
    return {"tool_id": c.string(), "beam_id": c.string(), "map_version": c.u32(),
            "frame_seq": c.u64(), "exposure_time": kerf_time(c), "publish_time": kerf_time(c),
            "position": c.array(c.f64, 3), "orientation": c.array(c.f64, 4),
            "covariance": c.array(c.f64, 36), "markers_used": c.u32(),
            "reprojection_rms_px": c.f32(), "state": c.i32()}


def beam_mesh(c):
    return {"beam_id": c.string(), "map_version": c.u32(), "vertices": c.seq(c.f32),
            "triangles": c.seq(c.u32)}


def beam_info(c):
    return {"beam_id": c.string(), "map_version": c.u32(), "family": c.string(),
            "tag_size": c.f64(), "num_markers": c.u32(), "num_vertices": c.u32(),
            "num_triangles": c.u32(), "updated": kerf_time(c)}


def tool_status(c):
    return {"tool_id": c.string(), "camera": c.string(), "camera_state": c.i32(),
            "camera_message": c.string(), "state": c.i32(), "beam_id": c.string(),
            "map_version": c.u32(), "fps": c.f64(), "latency_p50_ms": c.f64(),
            "latency_p99_ms": c.f64(), "frames_captured": c.u64(), "frames_published": c.u64(),
            "frames_dropped": c.u64(), "camera_reopens": c.u32()}


def server_status(c):
    return {"server_id": c.string(), "stamp": kerf_time(c), "version": c.string(),
            "num_beams": c.u32(), "mapping_busy": c.boolean(),
            "tools": c.seq(lambda: tool_status(c))}


def reply(c):
    return {"client_id": c.string(), "request_id": c.u64(), "kind": c.i32(), "code": c.i32(),
            "message": c.string(), "beam_id": c.string(), "map_version": c.u32(),
            "beams": c.seq(lambda: beam_info(c)), "mesh_error": c.string()}


def recording_status(c):
    return {"server_id": c.string(), "stamp": kerf_time(c), "recording": c.boolean(),
            "path": c.string(), "messages_written": c.u64(), "bytes_written": c.u64(),
            "dropped": c.u64(), "write_failures": c.u64(), "error": c.string()}


def transform_stamped(c):
    return {"header": header(c), "child_frame_id": c.string(),
            "translation": c.array(c.f64, 3), "rotation": c.array(c.f64, 4)}


def tf_message(c): return {"transforms": c.seq(lambda: transform_stamped(c))}


def pose_stamped(c):
    return {"header": header(c), "position": c.array(c.f64, 3),
            "orientation": c.array(c.f64, 4)}


def compressed_image(c):
    h = header(c)
    fmt = c.string()
    data = c.octets()
    return {"header": h, "format": fmt, "data_len": len(data), "data_head": data[:4].hex()}


def camera_info(c):
    return {"header": header(c), "height": c.u32(), "width": c.u32(),
            "distortion_model": c.string(), "d": c.seq(c.f64), "k": c.array(c.f64, 9),
            "r": c.array(c.f64, 9), "p": c.array(c.f64, 12), "binning_x": c.u32(),
            "binning_y": c.u32(),
            "roi": {"x_offset": c.u32(), "y_offset": c.u32(), "height": c.u32(),
                    "width": c.u32(), "do_rectify": c.boolean()}}


DECODERS = {
    "kerf/msg/ToolPose": tool_pose, "kerf/msg/BeamMesh": beam_mesh,
    "kerf/msg/BeamInfo": beam_info, "kerf/msg/ServerStatus": server_status,
    "kerf/msg/Reply": reply, "kerf/msg/RecordingStatus": recording_status,
    "tf2_msgs/msg/TFMessage": tf_message,
    "geometry_msgs/msg/PoseStamped": pose_stamped,
    "sensor_msgs/msg/CompressedImage": compressed_image,
    "sensor_msgs/msg/CameraInfo": camera_info,
}


def decode(msg_type, data):
    c = Cdr(data)
    value = DECODERS[msg_type](c)
    if len(c.b) - c.o >= 4:  # at most alignment padding may be left
        raise ValueError("%d bytes left after a %s" % (len(c.b) - c.o, msg_type))
    return value


def read_bag(folder):
    """[(topic, type, timestamp, value)] over every .db3 in order, and the topics."""
    files = sorted(glob.glob(os.path.join(folder, "*.db3")),
                   key=lambda p: int(re.search(r"_(\d+)\.db3$", p).group(1)))
    if not files:
        raise SystemExit("%s: no .db3 file" % folder)
    messages, topics = [], {}
    for path in files:
        db = sqlite3.connect(path)
        if db.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()[0] == 0:
            db.close()  # created by a writer killed before its schema was committed
            continue
        schema = db.execute("SELECT schema_version, ros_distro FROM schema").fetchall()
        if schema != [(3, "humble")]:
            raise SystemExit("%s: schema table %r, expected [(3, 'humble')]" % (path, schema))
        ids = {}
        for tid, name, typ, fmt, qos in db.execute(
                "SELECT id, name, type, serialization_format, offered_qos_profiles FROM topics"):
            if fmt != "cdr" or "reliability:" not in qos or "durability:" not in qos:
                raise SystemExit("%s: topic %s: format %r qos %r" % (path, name, fmt, qos))
            ids[tid] = (name, typ)
            topics[name] = typ
        for tid, ts, data in db.execute(
                "SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id"):
            name, typ = ids[tid]
            messages.append((name, typ, ts, decode(typ, data)))
        db.close()
    return messages, topics


def close(a, b, tol=1e-9):
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(close(a[k], b[k], tol) for k in a)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(close(x, y, tol) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return abs(a - b) <= tol * max(1.0, abs(a), abs(b))
    return a == b


def main():
    folder = sys.argv[1]
    messages, topics = read_bag(folder)
    meta = open(os.path.join(folder, "metadata.yaml")).read()
    for needed in ("rosbag2_bagfile_information:", "version: 5", "storage_identifier: sqlite3",
                   "relative_file_paths:", "topics_with_message_count:"):
        if needed not in meta:
            print("metadata.yaml lacks %r" % needed)
            return 1
    for name in topics:
        if "name: " + name not in meta:
            print("metadata.yaml does not list topic %s" % name)
            return 1
    stamps = [m[2] for m in messages]
    if stamps != sorted(stamps):
        print("timestamps out of order")
        return 1
    if len(sys.argv) < 3:
        for name, typ, ts, value in messages:
            print(json.dumps({"topic": name, "type": typ, "timestamp": ts, "value": value}))
        return 0
    expect = json.load(open(sys.argv[2]))
    errors = []
    if topics != expect["topics"]:
        errors.append("topics %r != expected %r" % (topics, expect["topics"]))
    got = [{"topic": n, "type": t, "timestamp": ts, "value": v} for n, t, ts, v in messages]
    if len(got) != len(expect["messages"]):
        errors.append("%d messages, expected %d" % (len(got), len(expect["messages"])))
    for i, (g, e) in enumerate(zip(got, expect["messages"])):
        if not close(e, g, 1e-6):
            errors.append("message %d differs:\n  got      %s\n  expected %s"
                          % (i, json.dumps(g), json.dumps(e)))
            if len(errors) > 5:
                break
    for e in errors:
        print(e)
    print("%s: %d messages on %d topics, %s" % (folder, len(got), len(topics),
                                                "OK" if not errors else "MISMATCH"))
    return 0 if not errors else 1


if __name__ == "__main__":
    sys.exit(main())
