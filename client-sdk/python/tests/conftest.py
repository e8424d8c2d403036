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

# The store (a 1 m box mesh for beam-7, tags 1 2 3) and kerfd.yaml are the
# ones the C# example and the .deb tests use.
sys.path.insert(0, str(SOURCE.resolve() / "tests/client"))
from with_kerfd import BOX_TRIANGLES, BOX_VERTICES, orbit_server_config, write_store  # noqa: E402


@pytest.fixture(scope="session")
def kerfd(tmp_path_factory):
    work = tmp_path_factory.mktemp("kerfd")
    store = work / "store"
    write_store(store)
    config = work / "kerfd.yaml"
    config.write_text(orbit_server_config("kerfd-pytest", DOMAIN, store, SOURCE.resolve()))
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
