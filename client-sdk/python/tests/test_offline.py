"""The offline helpers (no server): the same C++ code as the CLI."""
import csv
import math

import numpy as np
import pytest

import kerf


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def poses(n, offset=(0, 0, 0)):
    T = np.tile(np.eye(4), (n, 1, 1))
    for i in range(n):
        T[i, :3, :3] = rot_z(0.01 * i)
        T[i, :3, 3] = np.array([0.003 * i, 0.01 * math.sin(0.1 * i), 0.2]) + offset
    return 10.0 + np.arange(n) / 30.0, T


def test_calibration_files(tmp_path, shared_data):
    cam = kerf.read_calibration(shared_data / "tslam-calib-runcam-1280x720.yml")
    assert cam.model == "pinhole" and (cam.width, cam.height) == (1280, 720)
    np.testing.assert_allclose(cam.K[0, 0], 561.79718862595769)
    assert len(cam.distortion) == 5
    assert cam.description.startswith("camera: pinhole (radial-tangential, 5 coefficients)")
    px = cam.project(np.array([[0.0, 0.0, 1.0], [0.1, 0.0, 1.0]]))
    np.testing.assert_allclose(px[0], [cam.K[0, 2], cam.K[1, 2]])
    assert px[1, 0] > px[0, 0]
    tslam = tmp_path / "fisheye.yml"
    tslam.write_text(
        "%YAML:1.0\n---\nimage_width: 1280\nimage_height: 720\n"
        "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: f\n"
        "   data: [ 560., 0., 640., 0., 560., 360., 0., 0., 1. ]\n"
        "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: f\n"
        "   data: [ 0.02, -0.01, 0.002, -0.0003, 0. ]\nfisheye_model: 1\n")
    cam = kerf.read_calibration(tslam)
    assert cam.model == "fisheye" and cam.convention == "TSLAM fisheye_model: 1"
    bad = tmp_path / "bad.yml"
    bad.write_text(tslam.read_text().replace("640.", "99999."))
    with pytest.raises(ValueError, match=r"bad.yml.*camera_matrix\(0,2\) \(cx\)"):
        kerf.read_calibration(bad)


def test_map_round_trip_with_markers_as_numpy(tmp_path):
    ids = np.array([4, 5, 6])
    T = np.tile(np.eye(4), (3, 1, 1))
    for i in range(3):
        T[i, :3, :3] = rot_z(0.3 * i)
        T[i, :3, 3] = [0.025 * i, 0.0, 0.05]
    m = kerf.new_map("beam-py", "stag-hd11", 0.020, ids, T)
    path = tmp_path / "beam.kmap"
    kerf.write_map(path, m)
    back = kerf.read_map(path)
    assert back.beam_id == "beam-py" and back.family == "stag-hd11"
    np.testing.assert_array_equal(back.marker_ids, ids)
    np.testing.assert_allclose(back.T_beam_marker, T, atol=1e-12)
    assert back.corners.shape == (3, 4, 3)
    # Corner 0 (TL) is at (-s/2, s/2, 0) in the marker frame.
    tl = T[:, :3, :3] @ np.array([-0.01, 0.01, 0.0]) + T[:, :3, 3]
    np.testing.assert_allclose(back.corners[:, 0, :], tl, atol=1e-12)
    side = np.linalg.norm(back.corners[:, 1] - back.corners[:, 0], axis=1)
    np.testing.assert_allclose(side, 0.020, atol=1e-12)
    # Duplicate ids are refused by the validation, naming the file.
    m.set_markers(np.array([4, 4, 6]), T)
    with pytest.raises(ValueError, match="dup.kmap"):
        kerf.write_map(tmp_path / "dup.kmap", m)
    (tmp_path / "junk.kmap").write_bytes(b"not a map at all" * 4)
    with pytest.raises(ValueError, match="junk.kmap"):
        kerf.read_map(tmp_path / "junk.kmap")
    with pytest.raises(ValueError, match="not a rigid"):
        m.set_markers(ids, T * 2)


def test_tum_is_eight_columns_with_a_sidecar(tmp_path):
    t, T = poses(20)
    path = tmp_path / "poses.tum"
    kerf.write_tum(path, t, T, extras={"markers_used": [str(5 + i % 3) for i in range(20)]},
                   header=["from pytest"])
    # evo's reader: space-delimited csv rows, '#' comments, 8 floats a row.
    with open(path) as f:
        rows = [r for r in csv.reader(f, delimiter=" ") if not r[0].startswith("#")]
    assert len(rows) == 20 and all(len(r) == 8 for r in rows)
    np.array(rows, dtype=float)
    back = kerf.read_tum(path)
    np.testing.assert_allclose(back["timestamps"], t, atol=1e-9)
    np.testing.assert_allclose(back["T"], T, atol=1e-8)
    assert back["positions"].shape == (20, 3) and back["quaternions"].shape == (20, 4)
    assert back["extras"]["markers_used"][:3] == ["5", "6", "7"]
    assert back["sidecar"].endswith("poses.frames.csv")


def test_old_eleven_column_files_still_read(tmp_path):
    t, T = poses(3)
    path = tmp_path / "old.tum"
    path.write_text("1.0 0 0 0 0 0 0 1 7 0.210 tracking\n2.0 0 0 0 0 0 0 1 6 0.3 lost\n")
    back = kerf.read_tum(path)
    assert back["extras"]["state"] == ["tracking", "lost"]
    assert back["extras"]["markers_used"] == ["7", "6"]


def test_eval_poses_gives_the_cli_numbers(tmp_path):
    t, gt = poses(60)
    _, est = poses(60, offset=(0.0005, 0, 0))
    kerf.write_tum(tmp_path / "gt.tum", t, gt)
    kerf.write_tum(tmp_path / "est.tum", t[5:], est[5:],
                   extras={"markers_used": ["6"] * 55})
    r = kerf.eval_poses(tmp_path / "est.tum", tmp_path / "gt.tum", align=False)
    seq = r["sequence"]
    assert seq["gt_frames"] == 60 and seq["tracked_frames"] == 55
    assert seq["position_error_mm"]["mean"] == pytest.approx(0.5, abs=1e-6)
    assert seq["tags_per_frame"]["mean"] == pytest.approx(6.0)
    frames = seq["frames"]
    assert frames["tracked"].sum() == 55 and np.isnan(frames["position_error_mm"][:5]).all()
    with pytest.raises(ValueError, match="missing.tum"):
        kerf.eval_poses(tmp_path / "missing.tum", tmp_path / "gt.tum")


def test_frame_log(tmp_path):
    path = tmp_path / "frames.jsonl"
    path.write_text('{"frame": 0, "state": "tracking"}\n\n{"frame": 1, "state": "lost"}\n')
    assert [f["state"] for f in kerf.read_frame_log(path)] == ["tracking", "lost"]


def test_versions():
    assert kerf.__version__.count(".") == 2
    assert isinstance(kerf.IDL_VERSION, int)
    from kerf import _offline
    assert tuple(_offline.MAP_FORMAT_VERSION) == tuple(kerf.MAP_FORMAT_VERSION)
