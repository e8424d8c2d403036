"""kerf.Client against a real kerfd (conftest.py) on loopback.

The orbit source's poses are known exactly: at frame seq s (30 fps) the
camera is at (r cos a, r sin a, 0.2), a = 2 pi (s / 30) / 10, looking at the
beam origin; the pass-through tracker reports 1 mm / 1 mrad sigmas and the
configured 3 tags."""
import math
import threading
import time

import numpy as np
import pytest

import kerf


def orbit_position(radius, seq, fps=30.0):
    a = 2.0 * math.pi * (seq / fps) / 10.0
    return np.array([radius * math.cos(a), radius * math.sin(a), 0.2])


def check_orbit_pose(pose, radius=0.4):
    assert pose.tool_id == "drill"
    assert pose.state == "ok" and pose.ok
    assert pose.beam_id == "beam-7"
    np.testing.assert_allclose(pose.position, orbit_position(radius, pose.frame_seq), atol=1e-9)
    T = pose.T_beam_camera
    assert T.shape == (4, 4)
    np.testing.assert_allclose(T[:3, 3], pose.position)
    np.testing.assert_allclose(T[3], [0, 0, 0, 1])
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
    # The camera's z axis looks at the beam origin.
    np.testing.assert_allclose(T[:3, 2], -pose.position / np.linalg.norm(pose.position),
                               atol=1e-6)
    q = pose.quaternion
    assert q.shape == (4,) and abs(np.linalg.norm(q) - 1) < 1e-9
    C = pose.covariance
    assert C.shape == (6, 6)
    np.testing.assert_allclose(np.diag(C), 1e-6)
    assert pose.markers_used == 3
    assert pose.exposure_time <= pose.publish_time <= pose.receive_time
    assert 0 <= pose.latency < 1.0


def test_latest_pose_is_the_orbit(client):
    # "auto" finds beam-7 from the tags [1, 2, 3].
    deadline = time.time() + 10
    while (client.latest("drill") is None or not client.latest("drill").ok) and \
            time.time() < deadline:
        time.sleep(0.02)
    check_orbit_pose(client.latest("drill"))
    assert set(client.tools()) >= {"drill", "saw"}
    assert client.latest("no-such-tool") is None


def test_iterator_receives_consecutive_poses(client):
    with client.poses("drill", timeout=2.0) as stream:
        poses = [p for _, p in zip(range(15), stream)]
    assert len(poses) == 15
    seqs = [p.frame_seq for p in poses]
    assert seqs == sorted(seqs) and len(set(seqs)) == 15
    for p in poses:
        if p.ok:
            check_orbit_pose(p)
    assert stream.dropped == 0


def test_callback_runs_on_a_python_thread_and_never_blocks_dds(client):
    slow_calls, fast_calls = [], []
    main = threading.get_ident()

    def slow(pose):  # 10x slower than the pose rate
        slow_calls.append(threading.get_ident())
        time.sleep(0.3)

    slow_handle = client.on_pose(slow, tool="drill", maxsize=4)
    fast_handle = client.on_pose(lambda p: fast_calls.append(p.frame_seq), tool="drill")
    iterator_poses = []
    with client.poses("drill", timeout=2.0) as stream:
        start = time.time()
        for p in stream:
            iterator_poses.append(p)
            if time.time() - start > 1.5:
                break
    slow_handle.remove()
    fast_handle.remove()
    # The slow callback did not hold back the fast one or the iterator (30 fps).
    assert len(iterator_poses) >= 30
    assert len(fast_calls) >= 30
    assert 1 <= len(slow_calls) < len(fast_calls) / 3
    assert slow_handle.dropped > 0  # its queue overflowed instead of blocking
    assert main not in slow_calls


def test_a_raising_callback_keeps_running(client):
    def bad(pose):
        raise RuntimeError("boom")

    handle = client.on_pose(bad, tool="drill")
    time.sleep(0.5)
    handle.remove()
    assert len(handle.errors) >= 5
    assert all(isinstance(e, RuntimeError) for e in handle.errors)


def test_predict_extrapolates_along_the_orbit(client):
    # The SDK's model: constant velocity from the two newest OK samples. Take
    # two consecutive samples from the stream and predict 50 ms past the
    # newer one while it is still the latest.
    for attempt in range(20):
        with client.poses("drill", timeout=2.0) as stream:
            older, newer = stream.get(2.0), stream.get(2.0)
            predicted = client.predict("drill", newer.exposure_time + 0.05)
            still_latest = client.latest("drill").frame_seq == newer.frame_seq
        if still_latest and newer.frame_seq == older.frame_seq + 1 and older.ok and newer.ok:
            break
    else:
        pytest.fail("never got two consecutive samples before the next one arrived")
    assert predicted.exposure_time == pytest.approx(newer.exposure_time + 0.05)
    dt = newer.exposure_time - older.exposure_time
    velocity = (newer.position - older.position) / dt
    np.testing.assert_allclose(predicted.position, newer.position + velocity * 0.05, atol=1e-9)
    # And it moved ahead along the orbit, not back.
    step = newer.position - older.position
    assert np.dot(predicted.position - newer.position, step) > 0


def test_requests_and_reply_codes_as_exceptions(client):
    reply = client.relocalize("drill", "beam-7")
    assert reply.ok and reply.beam_id == "beam-7"
    beams = client.list_beams()
    assert [b.beam_id for b in beams] == ["beam-7"]
    with pytest.raises(kerf.UnknownTool) as e:
        client.relocalize("no-such-tool", "auto")
    assert e.value.field == "tool_id" and e.value.code == 2
    assert "no-such-tool" in str(e.value) and "tool_id" in str(e.value)
    with pytest.raises(kerf.UnknownBeam) as e:
        client.relocalize("drill", "no-such-beam")
    assert e.value.field == "beam_id" and e.value.code == 3
    assert isinstance(e.value, kerf.RequestError)
    # A pose-only server has no mapping backend: said, as NotAvailable.
    with pytest.raises(kerf.NotAvailable):
        client.start_mapping("drill", "beam-new")
    # Malformed: an empty tool id.
    with pytest.raises(kerf.MalformedRequest) as e:
        client.relocalize("", "auto")
    assert e.value.code == 1


def test_mesh_as_numpy(client):
    from conftest import BOX_TRIANGLES, BOX_VERTICES
    mesh = client.get_mesh("beam-7", timeout=10)
    assert mesh.beam_id == "beam-7"
    assert mesh.vertices.shape == (8, 3) and mesh.vertices.dtype == np.float32
    assert mesh.triangles.shape == (12, 3) and mesh.triangles.dtype == np.uint32
    np.testing.assert_allclose(mesh.vertices, np.array(BOX_VERTICES, dtype=np.float32))
    np.testing.assert_array_equal(mesh.triangles, np.array(BOX_TRIANGLES))
    assert "beam-7" in client.mesh_ids()
    assert client.mesh("beam-7").map_version == mesh.map_version


def test_status_names_the_tools(client):
    deadline = time.time() + 5
    while client.status() is None and time.time() < deadline:
        time.sleep(0.05)
    status = client.status()
    assert status.server_id == "kerfd-pytest"
    tools = {t.tool_id: t for t in status.tools}
    assert set(tools) == {"drill", "saw"}
    assert tools["drill"].camera_state == "ok"
    assert tools["drill"].fps > 10


def test_no_server_is_an_exception_naming_the_request():
    with kerf.Client(domain_id=76, request_timeout=0.5) as lonely:
        assert not lonely.wait_for_server(0.3)
        with pytest.raises(kerf.NoServer) as e:
            lonely.relocalize("drill", "auto")
        assert e.value.code == -2 and "relocalize" in str(e.value)
