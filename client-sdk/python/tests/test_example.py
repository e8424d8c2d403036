"""The example script against the live kerfd, with the orbit's exact ground
truth: it prints poses, reports the error and writes the plot."""
import math
import os
import pathlib
import subprocess
import sys

import numpy as np

import kerf

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "poses_and_error.py"


def test_example_prints_poses_and_plots_the_error(kerfd, client, tmp_path):
    # Ground truth: the orbit source's pose at each frame seq (conftest.py),
    # stamped with the exposure times the server uses for those frames.
    latest = client.latest("drill")
    seq0, t0 = latest.frame_seq, latest.exposure_time
    t = t0 + (np.arange(-30, 600) / 30.0)
    T = np.tile(np.eye(4), (len(t), 1, 1))
    for i, s in enumerate(range(seq0 - 30, seq0 + 600)):
        a = 2 * math.pi * (s / 30.0) / 10.0
        c = np.array([0.4 * math.cos(a), 0.4 * math.sin(a), 0.2])
        z = -c / np.linalg.norm(c)
        x = np.array([-math.sin(a), math.cos(a), 0.0])
        x = x - x.dot(z) * z
        x /= np.linalg.norm(x)
        T[i, :3, :3] = np.column_stack([x, np.cross(z, x), z])
        T[i, :3, 3] = c
    kerf.write_tum(tmp_path / "gt.tum", t, T)
    plot = tmp_path / "error.png"
    run = subprocess.run(
        [sys.executable, str(EXAMPLE), "--tool", "drill", "--domain", str(kerfd["domain"]),
         "--seconds", "1.5", "--gt", str(tmp_path / "gt.tum"), "--plot", str(plot),
         "--tum", str(tmp_path / "live.tum")],
        capture_output=True, text=True, timeout=60, env=dict(os.environ, MPLBACKEND="Agg"))
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert sum(1 for l in lines if l.startswith("drill ok")) >= 30
    summary = [l for l in lines if "position error mean" in l][0]
    mean_mm = float(summary.split("position error mean ")[1].split(" mm")[0])
    mean_deg = float(summary.split("rotation error mean ")[1].split(" deg")[0])
    # Exposure stamps differ from the ideal frame times by the source's
    # scheduling jitter (a few ms, tens under load): at 0.25 m/s and 36 deg/s
    # that is millimetres and a fraction of a degree; a wrong pose (frame,
    # sign, transposed rotation) is off by centimetres and tens of degrees.
    assert mean_mm < 8.0, summary
    assert mean_deg < 2.0, summary
    assert plot.stat().st_size > 5000 and plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = kerf.eval_poses(tmp_path / "live.tum", tmp_path / "gt.tum", align=False, max_dt=0.02)
    assert r["sequence"]["tracked_frames"] >= 30
