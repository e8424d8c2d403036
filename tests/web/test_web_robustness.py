"""Hostile and broken WebSocket clients never crash or stall kerfd: garbage
frames, unknown message types, invalid UTF-8, oversized messages, raw bytes
that are not HTTP, a client that never reads, one that reads slowly, too
many clients. Meanwhile a well-behaved client keeps getting fresh poses and
the tools keep their 30 fps (kerf/status over DDS is the judge)."""
import json
import os
import socket
import struct
import tempfile
import threading
import time

import pytest
import websocket

import kerf_web_testlib as lib

DOMAIN = 94
OUT = tempfile.mkdtemp(prefix="kerf-web-robust-")


@pytest.fixture(scope="module")
def kerfd():
    tools = lib.orbit_tool("drill") + lib.orbit_tool("saw", radius=0.6)
    with lib.Kerfd(os.path.join(OUT, "kerfd"), DOMAIN, tools, web_extra="max_clients: 6") as k:
        yield k
        # The last test stops it on purpose; nothing may have killed it.
        assert k.proc.poll() in (None, 0), "kerfd died:\n" + k.log_text()


def ws_url(k):
    return k.url.replace("http://", "ws://") + "ws"


class Client:
    """A well-behaved client: reads and acks everything on its own thread."""

    def __init__(self, url):
        self.ws = websocket.create_connection(url, timeout=10)
        self.received = 0
        self.poses = []
        self.errors = []
        self.hello = None
        self.stop = False
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self):
        while not self.stop:
            try:
                op, data = self.ws.recv_data()
            except Exception:
                return
            self.received += 1
            if op == websocket.ABNF.OPCODE_TEXT:
                m = json.loads(data)
                if m["type"] == "pose":
                    self.poses.append((time.time(), m))
                elif m["type"] == "hello":
                    self.hello = m
                elif m["type"] == "error":
                    self.errors.append(m["message"])
            try:
                self.ws.send(json.dumps({"type": "ack", "count": self.received}))
            except Exception:
                return

    def rate(self, tool, seconds):
        now = time.time()
        return sum(1 for t, m in self.poses if m["tool_id"] == tool and t > now - seconds) / seconds

    def close(self):
        self.stop = True
        self.ws.close()


def dds_fps(domain):
    """The tools' fps as kerf/status reports it (kerf watch --status)."""
    r = lib.subprocess.run([lib.KERF, "watch", "--domain", str(domain), "--tool", "none",
                            "--status", "--duration", "2.5", "--wait", "10"],
                           capture_output=True, text=True, timeout=60, env=lib.dds_env())
    fps = {}
    for line in r.stderr.splitlines():
        if line.startswith("status "):
            f = line.split()
            fps[f[1].rstrip(":")] = float(f[f.index("fps") + 1])
    return fps


def closed_by_server(ws, timeout=10):
    ws.settimeout(timeout)
    try:
        while True:
            op, _ = ws.recv_data(control_frame=True)
            if op == websocket.ABNF.OPCODE_CLOSE:
                return True
    except (websocket.WebSocketConnectionClosedException, ConnectionError, OSError):
        return True
    except websocket.WebSocketTimeoutException:
        return False


def test_garbage_unknown_and_invalid_messages(kerfd):
    good = Client(ws_url(kerfd))
    bad = websocket.create_connection(ws_url(kerfd), timeout=10)
    bad.send("this is not json")
    bad.send(json.dumps({"type": "launch"}))
    bad.send(json.dumps({"type": "request", "request_id": 1, "kind": "explode"}))
    bad.send_binary(b"\x00\x01\x02garbage")
    errors = []
    bad.settimeout(10)
    received = 0
    while len(errors) < 4:
        op, data = bad.recv_data()
        received += 1
        if op == websocket.ABNF.OPCODE_TEXT:
            m = json.loads(data)
            if m["type"] == "error":
                errors.append(m["message"])
        bad.send(json.dumps({"type": "ack", "count": received}))
    assert any("not JSON" in e for e in errors), errors
    assert any("unknown 'launch'" in e for e in errors), errors
    assert any("unknown 'explode'" in e for e in errors), errors
    # A flood of garbage: the connection is closed, nothing else happens.
    for i in range(40):
        try:
            bad.send("{{{" * 10)
        except Exception:
            break
    assert closed_by_server(bad)
    assert "too many malformed messages" in kerfd.log_text()
    # Invalid UTF-8 in a text frame breaks the WebSocket protocol: closed (1007).
    utf = websocket.create_connection(ws_url(kerfd), timeout=10)
    utf.send(b"\xff\xfe invalid utf-8", opcode=websocket.ABNF.OPCODE_TEXT)
    assert closed_by_server(utf)
    time.sleep(1.0)
    assert good.rate("drill", 1.0) >= 15
    good.close()


def test_oversized_messages_close_only_that_connection(kerfd):
    good = Client(ws_url(kerfd))
    big = websocket.create_connection(ws_url(kerfd), timeout=10)
    try:
        big.send("x" * (2 << 20))  # 2 MB > max_message_bytes (64 KB)
    except Exception:
        pass
    assert closed_by_server(big)
    # Fragmented: each fragment small, the message too big.
    frag = websocket.create_connection(ws_url(kerfd), timeout=10)
    try:
        frag.send_frame(websocket.ABNF.create_frame("a" * 40000, websocket.ABNF.OPCODE_TEXT, fin=0))
        frag.send_frame(websocket.ABNF.create_frame("a" * 40000, websocket.ABNF.OPCODE_CONT, fin=1))
    except Exception:
        pass
    assert closed_by_server(frag)
    # A frame header claiming more than civetweb will hold: the socket closes.
    raw = socket.create_connection(("127.0.0.1", lib.port_of(kerfd.url)), timeout=10)
    raw.sendall(b"GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n")
    raw.recv(4096)
    raw.sendall(bytes([0x81, 0xFF]) + struct.pack(">Q", 1 << 62) + b"mask")
    raw.settimeout(10)
    try:
        while raw.recv(65536):
            pass
    except (ConnectionError, socket.timeout):
        pass
    raw.close()
    assert "Message too big" in kerfd.log_text()
    time.sleep(0.5)
    assert good.rate("drill", 0.5) >= 10
    good.close()


def test_raw_bytes_and_half_requests(kerfd):
    port = lib.port_of(kerfd.url)
    for payload in (os.urandom(3000), b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n",
                    b"\x16\x03\x01\x00\xa5\x01\x00\x00\xa1\x03\x03" + os.urandom(64)):
        s = socket.create_connection(("127.0.0.1", port), timeout=10)
        s.sendall(payload)
        s.close()
    c = Client(ws_url(kerfd))
    deadline = time.time() + 10
    while c.hello is None and time.time() < deadline:
        time.sleep(0.05)
    assert c.hello and c.hello["protocol"] == 1
    c.close()


def test_stalled_and_slow_clients_never_slow_the_tools(kerfd):
    good = Client(ws_url(kerfd))
    opened = []
    try:
        # Never reads (and never acks): gets its window of messages, then nothing.
        stalled = [websocket.create_connection(ws_url(kerfd), timeout=10) for _ in range(2)]
        opened += stalled
        # Reads one message every 0.5 s, acking it: throttled to fresh values.
        slow = websocket.create_connection(ws_url(kerfd), timeout=10)
        opened.append(slow)
        slow_ages = []
        received = 0
        t_start = time.time()
        t_end = t_start + 7
        while time.time() < t_end:
            op, data = slow.recv_data()
            received += 1
            if op == websocket.ABNF.OPCODE_TEXT:
                m = json.loads(data)
                if m["type"] == "pose" and time.time() > t_start + 3:  # after the first window
                    slow_ages.append(time.time() - m["publish_time"])
            slow.send(json.dumps({"type": "ack", "count": received}))
            time.sleep(0.5)
        fps = dds_fps(DOMAIN)
        assert fps.get("drill", 0) >= 27 and fps.get("saw", 0) >= 27, fps
        # The good client keeps getting fresh poses (a Python thread on a
        # loaded machine: at least half of the 30 a second, not a trickle).
        assert good.rate("drill", 2.0) >= 15 and good.rate("saw", 2.0) >= 15
        assert time.time() - good.poses[-1][1]["publish_time"] < 0.5  # and fresh
        # What the slow client got was new when it got it, not a backlog.
        assert len(slow_ages) >= 3 and max(slow_ages) < 1.0, slow_ages
        # Too many clients: the extra ones are refused, the others go on.
        refused = 0
        for _ in range(6):
            try:
                opened.append(websocket.create_connection(ws_url(kerfd), timeout=5))
            except Exception:
                refused += 1
        assert refused >= 1
        assert "web.max_clients" in kerfd.log_text()
    finally:
        for w in opened:
            w.close()
        good.close()
    time.sleep(1.5)
    later = Client(ws_url(kerfd))  # the slots came back
    deadline = time.time() + 10
    while not later.poses and time.time() < deadline:
        time.sleep(0.05)
    assert later.poses
    later.close()


def test_shutdown_with_clients_connected_is_clean(kerfd):
    clients = [Client(ws_url(kerfd)) for _ in range(2)]
    stalled = websocket.create_connection(ws_url(kerfd), timeout=10)
    time.sleep(0.5)
    t0 = time.time()
    assert kerfd.stop(timeout=20) == 0, kerfd.log_text()
    assert time.time() - t0 < 10
    stalled.close()
    for c in clients:
        c.close()
