"""A real kerfd on loopback for the Python client's tests.

kerfd runs with an orbit pose source (tool "drill", 30 fps, beam "auto" from
the tags [1, 2, 3]) and a plain store folder with one beam mesh
(beam-7.ply + beam-7.ids), on DDS domain 77 with the loopback Cyclone
configuration. The session fixture starts it once and stops it (SIGTERM)
after the tests.
"""
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

BUILD = pathlib.Path(os.environ.get("KERF_BUILD_DIR", "build/release"))
SOURCE = pathlib.Path(os.environ.get("KERF_SOURCE_DIR", "."))
DOMAIN = 77

# A closed 1 m x 0.1 m x 0.1 m box, as the beam's mesh.
BOX_VERTICES = [(x, y, z) for x in (-0.5, 0.5) for y in (-0.05, 0.05) for z in (-0.05, 0.05)]
BOX_TRIANGLES = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
                 (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]


def write_box_ply(path):
    lines = ["ply", "format ascii 1.0", f"element vertex {len(BOX_VERTICES)}",
             "property float x", "property float y", "property float z",
             f"element face {len(BOX_TRIANGLES)}", "property list uchar int vertex_indices",
             "end_header"]
    lines += [" ".join(str(c) for c in v) for v in BOX_VERTICES]
    lines += ["3 " + " ".join(str(i) for i in t) for t in BOX_TRIANGLES]
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture(scope="session")
def kerfd(tmp_path_factory):
    work = tmp_path_factory.mktemp("kerfd")
    store = work / "store"
    store.mkdir()
    write_box_ply(store / "beam-7.ply")
    (store / "beam-7.ids").write_text("1 2 3\n")
    config = work / "kerfd.yaml"
    config.write_text(
        "server_id: kerfd-pytest\nlog_level: info\nstatus_period_s: 0.2\n"
        f"dds: {{domain: {DOMAIN}, config: '{SOURCE / 'deploy/cyclonedds-loopback.xml'}'}}\n"
        f"store: '{store}'\n"
        "tools:\n"
        "  - {tool_id: drill, source: 'orbit:0.4', fps: 30, beam: auto, markers: [1, 2, 3]}\n"
        "  - {tool_id: saw, source: 'orbit:0.6', fps: 30, beam: '', markers: [1]}\n")
    log = open(work / "kerfd.log", "w")
    process = subprocess.Popen([str(BUILD / "server/service/kerfd/kerfd"), "--config",
                                str(config)], stdout=log, stderr=subprocess.STDOUT)
    yield {"process": process, "domain": DOMAIN, "log": work / "kerfd.log", "work": work}
    process.send_signal(signal.SIGTERM)
    try:
        process.wait(10)
    except subprocess.TimeoutExpired:
        process.kill()
    log.close()


@pytest.fixture
def client(kerfd):
    import kerf
    c = kerf.Client(domain_id=kerfd["domain"])
    assert c.wait_for_server(20.0), (kerfd["log"].read_text())
    deadline = time.time() + 10
    while c.latest("drill") is None and time.time() < deadline:
        time.sleep(0.02)
    yield c
    c.close()


@pytest.fixture(scope="session")
def shared_data():
    return pathlib.Path(os.environ.get("KERF_SHARED_DATA", SOURCE.parent / "shared/data"))
