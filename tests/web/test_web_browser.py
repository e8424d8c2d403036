"""The workshop screen in a real headless Chromium, served by a kerfd on
loopback running the synthetic workshop (the jointed beam, drill and saw
cameras replayed at 30 fps, tracked against the store's map). Checks what a
person would see: the mesh arrived (as DDS delivers it), poses update with
the values DDS carries, the AR view shows frames with the beam's contours,
a request button gets the DDS reply, and the 3D picture shows the beam where
its projected silhouette says it must be."""
import json
import os
import shutil
import tempfile
import time

import numpy as np
import pytest
from PIL import Image, ImageDraw

import kerf_web_testlib as lib

DOMAIN = 93
OUT = os.environ.get("KERF_WEB_OUT") or tempfile.mkdtemp(prefix="kerf-web-test-")


@pytest.fixture(scope="module")
def workshop():
    return lib.render_workshop(os.path.join(OUT, "workshop"), frames=int(os.environ.get("KERF_WEB_FRAMES", "12")))


@pytest.fixture(scope="module")
def kerfd(workshop):
    w = os.path.join(OUT, "workshop")
    tools = lib.image_tool("drill", w) + lib.image_tool("saw", w)
    with lib.Kerfd(os.path.join(OUT, "kerfd"), DOMAIN, tools, store=workshop["store"]) as k:
        yield k
        assert k.alive(), "kerfd died during the browser tests:\n" + k.log_text()


@pytest.fixture(scope="module")
def browser():
    d = lib.chrome(1280, 800)
    yield d
    d.quit()


def screenshot(driver, name):
    path = os.path.join(OUT, name)
    driver.save_screenshot(path)
    dest = os.environ.get("KERF_WEB_SCREENSHOTS")
    if dest:
        os.makedirs(dest, exist_ok=True)
        shutil.copy(path, os.path.join(dest, name))
    return path


def test_3d_view_mesh_and_live_poses_match_dds(kerfd, browser):
    browser.get(kerfd.url + "3d")
    mesh = lib.wait_for(browser, "kerf.stats.meshes['demo-beam']", timeout=60)
    ref = lib.dds_mesh(DOMAIN, "demo-beam")
    assert mesh["num_vertices"] == ref["num_vertices"] > 0
    assert mesh["num_triangles"] == ref["num_triangles"] > 0
    assert mesh["map_version"] == ref["map_version"]
    assert mesh["index_sum"] == ref["index_sum"]
    np.testing.assert_allclose(mesh["vertex_sum"], ref["vertex_sum"], rtol=0, atol=1e-9)
    assert mesh["num_tags"] > 50  # the map's tags are drawn too

    # N updates within T seconds, and the same values kerf watch gets over DDS.
    # The rate is the tools' (image tracking on a loaded machine may run below
    # 30 fps): the browser must get (nearly) every pose DDS carries.
    lib.wait_for(browser, "kerf.stats.poses['drill'] > 0", timeout=60)
    reference = lib.watch(DOMAIN, "drill", duration=8)
    time.sleep(1.0)  # kerf watch joins the domain
    t0 = browser.execute_script("return kerf.stats.poses['drill']")
    time.sleep(6.0)
    t1 = browser.execute_script("return kerf.stats.poses['drill']")
    dds = reference.result()
    assert len(dds) >= 10, f"kerf watch got {len(dds)} drill poses in 8 s"
    span = dds[-1]["exposure_time"] - dds[0]["exposure_time"]
    dds_in_6s = (len(dds) - 1) / span * 6.0
    # A page starved of CPU (this machine runs at load 15-25) skips poses by
    # design (it gets the newest); it must still get a steady share.
    assert t1 - t0 >= max(8, 0.5 * dds_in_6s), \
        f"{t1 - t0} drill poses in the browser in 6 s, DDS carries {dds_in_6s:.1f}"
    log = browser.execute_script("return kerf.stats.poseLog.filter(p => p.tool_id === 'drill')")
    by_seq = {p["frame_seq"]: p for p in log}
    matched = 0
    for d in dds:
        b = by_seq.get(d["frame_seq"])
        if b is None or d["state"] != "ok":
            continue
        assert b["state"] == 1 and b["beam_id"] == d["beam_id"] == "demo-beam"
        # kerf watch prints 6 decimals: equal to within its rounding.
        np.testing.assert_allclose(b["position"], d["position"], atol=6e-7)
        np.testing.assert_allclose(b["orientation"], d["orientation"], atol=6e-7)
        matched += 1
    # Enough DDS samples reached the page to compare (a page that lags gets
    # the newest pose instead of every pose: on this loaded machine a
    # software-rendering Chromium skips half of them, by design).
    assert matched >= 8, \
        f"{matched} poses matched between DDS ({len(dds)}) and the browser ({len(log)})"


def silhouette_mask(state, vertices, triangles, size):
    """The beam's projected silhouette, rasterised from the DDS mesh with the
    page's own camera (the rendered expectation)."""
    P = np.array(state["projection"]).reshape(4, 4).T  # three.js: column-major
    V = np.array(state["view"]).reshape(4, 4).T
    v = np.array(vertices, dtype=np.float64).reshape(-1, 3)
    h = np.c_[v, np.ones(len(v))] @ (P @ V).T
    ndc = h[:, :3] / h[:, 3:4]
    rect, dpr = state["rect"], state["dpr"]  # screenshot pixels per CSS pixel
    px = (rect["left"] + (ndc[:, 0] + 1) / 2 * state["width"]) * dpr
    py = (rect["top"] + (1 - ndc[:, 1]) / 2 * state["height"]) * dpr
    img = Image.new("L", size, 0)
    draw = ImageDraw.Draw(img)
    t = np.array(triangles).reshape(-1, 3)
    for a, b, c in t:
        draw.polygon([(px[a], py[a]), (px[b], py[b]), (px[c], py[c])], fill=255)
    return np.array(img) > 0


def test_3d_screenshot_shows_the_beam_where_it_projects(kerfd, browser):
    browser.get(kerfd.url + "3d")
    lib.wait_for(browser, "kerf.stats.meshes['demo-beam'] && kerf.view3d.cameraState().rendered > 2", timeout=60)
    lib.wait_for(browser, "kerf.stats.poses['drill'] > 5 && kerf.stats.poses['saw'] > 5", timeout=60)
    time.sleep(0.5)
    mesh_file = os.path.join(OUT, "dds-mesh.json")
    lib.dds_mesh(DOMAIN, "demo-beam", mesh_file)
    ref = json.load(open(mesh_file))
    state = browser.execute_script("kerf.view3d.dirty = true; return kerf.view3d.cameraState()")
    time.sleep(0.3)
    state = browser.execute_script("return kerf.view3d.cameraState()")
    path = screenshot(browser, "web-3d.png")
    shot = np.array(Image.open(path).convert("RGB")).astype(int)
    size = (shot.shape[1], shot.shape[0])
    expected = silhouette_mask(state, ref["vertices"], ref["triangles"], size)
    # Beam pixels: the wood colour under the lights (r > g > b, warm), not the
    # dark background nor the cyan frustums.
    r, g, b = shot[..., 0], shot[..., 1], shot[..., 2]
    beam = (r > 60) & (r > b + 25) & (r >= g)
    canvas = np.zeros_like(expected)
    rect = state["rect"]
    y0, y1 = int(rect["top"] * state["dpr"]), int((rect["top"] + state["height"]) * state["dpr"])
    canvas[y0:y1, :] = True
    inter = (beam & expected & canvas).sum()
    union = ((beam | expected) & canvas).sum()
    iou = inter / max(union, 1)
    # The comparison as a picture: red = expected only, green = seen only, yellow = both.
    diff = np.zeros(shot.shape, dtype=np.uint8)
    diff[..., 0] = (expected & canvas) * 255
    diff[..., 1] = (beam & canvas) * 255
    Image.fromarray(diff).save(os.path.join(OUT, "web-3d-silhouette.png"))
    assert expected.sum() > 5000, "the beam projects to almost nothing: camera not fitted?"
    assert iou > 0.85, f"beam pixels vs projected silhouette IoU {iou:.3f}"


def test_ar_view_shows_tracked_frames_with_contours(kerfd, browser):
    browser.get(kerfd.url + "ar/drill")
    lib.wait_for(browser, "kerf.ar.drawn >= 10", timeout=60)
    f = browser.execute_script("return kerf.ar.lastFrame")
    assert (f["width"], f["height"]) == (1280, 720)
    log = browser.execute_script("return kerf.stats.frameLog.filter(x => x.tool_id === 'drill')")
    seqs = [x["frame_seq"] for x in log]
    assert len(set(seqs)) == len(seqs) and seqs == sorted(seqs), "frames repeated or out of order"
    lib.wait_for(browser, "kerf.ar.lastFrame.state === 1", timeout=30)
    time.sleep(0.5)
    path = screenshot(browser, "web-ar-drill.png")
    shot = np.array(Image.open(path).convert("RGB")).astype(int)
    # The contours are drawn in amber (RGB 255, 220, 0) at the tracked pose.
    amber = (shot[..., 0] > 200) & (shot[..., 1] > 160) & (shot[..., 2] < 90)
    assert amber.sum() > 500, f"no beam contours in the AR view ({amber.sum()} amber pixels)"
    big = browser.execute_script(
        "return parseFloat(getComputedStyle(document.getElementById('ar-state')).fontSize)")
    assert big >= 28, f"state text {big}px: not legible on a tool-mounted screen"


def test_request_buttons_get_the_dds_replies(kerfd, browser):
    browser.get(kerfd.url + "status")
    lib.wait_for(browser, "document.getElementById('relocalize-saw')", timeout=30)
    lib.wait_for(browser, "document.querySelector('#beams-table tbody tr')", timeout=30)
    box = browser.find_element("id", "beam-input")
    box.clear()
    box.send_keys("no-such-beam")
    browser.find_element("id", "relocalize-saw").click()
    reply = lib.wait_for(browser, "kerf.stats.replies.find(r => r.kind_name === 'relocalize')", timeout=30)
    assert reply["code"] == 3 and reply["code_name"] == "unknown_beam", reply
    text = lib.wait_for(browser, "document.querySelector('#replies li').textContent", timeout=10)
    assert "UNKNOWN_BEAM (3)" in text
    code, out = lib.kerf_request(DOMAIN, "relocalize", "--tool", "saw", "--beam", "no-such-beam")
    assert "unknown beam" in out.lower() and code != 0  # the same answer over DDS
    box.clear()
    box.send_keys("demo-beam")
    browser.find_element("id", "relocalize-saw").click()
    ok = lib.wait_for(browser, "kerf.stats.replies.filter(r => r.kind_name === 'relocalize' && r.code === 0)[0]",
                      timeout=30)
    assert ok["code_name"] == "ok"
    # Start mapping with an unknown tool id is refused with the DDS code too.
    reply = browser.execute_async_script(
        "const done = arguments[arguments.length - 1];"
        "kerf.conn.request('start_mapping', {tool_id: 'router', beam_id: 'x'}).then(done, e => done(String(e)));")
    assert reply["code"] == 2 and "drill" in reply["message"], reply
    lib.wait_for(browser, "kerf.stats.poses['saw'] > 0 && "
                          "kerf.stats.poseLog.filter(p => p.tool_id === 'saw').slice(-1)[0].state === 1",
                 timeout=60)
    screenshot(browser, "web-status.png")


def test_guidance_slots_render(kerfd, browser):
    """The page side of guidance (#15) before kerfd sends it: a planned hole
    drawn in its state's colour where it projects, the numbers in the AR
    view coloured against their tolerance."""
    browser.get(kerfd.url + "3d")
    lib.wait_for(browser, "kerf.stats.meshes['demo-beam'] && kerf.view3d.cameraState().rendered > 0", 60)
    hole = {"id": "h1", "start": [0.0, 0.0, 0.08], "end": [0.0, 0.0, 0.02], "radius": 0.02, "state": "done"}
    browser.execute_script(
        "kerf.conn.dispatch({type: 'operations', beam_id: 'demo-beam', map_version: 1, holes: [arguments[0]],"
        " cuts: [{id: 'c1', state: 'todo', faces: [[[0.2,-0.1,0.07],[0.25,-0.1,0.07],[0.25,0.1,0.07]]]}]}, null, 0);"
        "kerf.view3d.dirty = true;", hole)
    assert browser.execute_script("return kerf.view3d.operations.children.length") == 2
    time.sleep(0.5)
    state = browser.execute_script("return kerf.view3d.cameraState()")
    P = np.array(state["projection"]).reshape(4, 4).T
    V = np.array(state["view"]).reshape(4, 4).T
    c = P @ V @ np.array([0.0, 0.0, 0.05, 1.0])
    x = (state["rect"]["left"] + (c[0] / c[3] + 1) / 2 * state["width"]) * state["dpr"]
    y = (state["rect"]["top"] + (1 - c[1] / c[3]) / 2 * state["height"]) * state["dpr"]
    shot = np.array(Image.open(screenshot(browser, "web-3d-guidance.png")).convert("RGB")).astype(int)
    patch = shot[int(y) - 2:int(y) + 3, int(x) - 2:int(x) + 3].reshape(-1, 3).mean(axis=0)
    assert patch[1] > 150 and patch[1] > patch[0] + 60, f"hole not drawn green at ({x:.0f}, {y:.0f}): {patch}"
    browser.get(kerfd.url + "ar/drill")
    lib.wait_for(browser, "kerf.ar.drawn > 0", 60)
    browser.execute_script(
        "kerf.conn.dispatch({type: 'guidance', tool_id: 'drill', operation_id: 'h1', fields: ["
        "{label: 'to start', value: 0.4, unit: 'mm', tolerance: 0.5},"
        "{label: 'angle', value: 2.5, unit: 'deg', tolerance: 0.5}]}, null, 0)")
    nums = browser.execute_script(
        "return Array.from(document.querySelectorAll('#guidance .num')).map(e => [e.textContent, e.className])")
    assert nums == [["0.4 mm", "num good"], ["2.5 deg", "num far"]], nums


def test_phone_sized_viewport(kerfd):
    phone = lib.chrome(390, 844, mobile=True)
    try:
        for page in ("ar/saw", "status", "3d"):
            phone.get(kerfd.url + page)
            lib.wait_for(phone, "kerf.conn.hello", timeout=30)
            time.sleep(1.0)
            overflow = phone.execute_script(
                "return document.documentElement.scrollWidth - window.innerWidth")
            if page != "status":  # the status table may scroll sideways
                assert overflow <= 1, f"/{page} is {overflow}px wider than a phone"
        lib.wait_for(phone, "kerf.view3d.cameraState().rendered > 0", timeout=30)
        screenshot(phone, "web-phone-3d.png")
    finally:
        phone.quit()
