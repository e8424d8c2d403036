#!/usr/bin/python3
"""The demo's look at the workshop screen: a headless Chromium opens kerfd's
web view, waits for the mesh, live poses and AR frames, and saves
OUT/web-3d.png and OUT/web-ar-<tool>.png; prints one summary line per page.

  /usr/bin/python3 tools/demo/web_screenshots.py URL OUT TOOL [TOOL...]"""
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../tests/web"))
import kerf_web_testlib as lib  # noqa: E402


def main():
    if len(sys.argv) < 4:
        print(__doc__, file=sys.stderr)
        return 2
    url, out, tools = sys.argv[1], sys.argv[2], sys.argv[3:]
    d = lib.chrome(1280, 800)
    summary = {}
    try:
        d.get(url + "3d")
        lib.wait_for(d, "Object.keys(kerf.stats.meshes).length && kerf.view3d.cameraState().rendered > 2", 60)
        lib.wait_for(d, " && ".join(f"kerf.stats.poses[{json.dumps(t)}] > 10" for t in tools), 60)
        p0 = d.execute_script("return Object.assign({}, kerf.stats.poses)")
        time.sleep(3.0)
        p1 = d.execute_script("return Object.assign({}, kerf.stats.poses)")
        d.save_screenshot(os.path.join(out, "web-3d.png"))
        lat = d.execute_script("const l = kerf.stats.latenciesMs.slice(-300); "
                               "return [kerf.quantile(l, 0.5), kerf.quantile(l, 0.99)]")
        meshes = d.execute_script("return kerf.stats.meshes")
        summary["3d"] = {"meshes": meshes, "poses_per_s": {t: (p1[t] - p0[t]) / 3.0 for t in tools},
                         "latency_ms": lat}
        for t in tools:
            d.get(url + "ar/" + t)
            lib.wait_for(d, "kerf.ar.drawn >= 15", 60)
            a0 = d.execute_script("return kerf.ar.drawn")
            time.sleep(3.0)
            a1 = d.execute_script("return kerf.ar.drawn")
            d.save_screenshot(os.path.join(out, f"web-ar-{t}.png"))
            summary["ar-" + t] = {"fps": (a1 - a0) / 3.0, "last": d.execute_script("return kerf.ar.lastFrame")}
    finally:
        d.quit()
    m = next(iter(summary["3d"]["meshes"].items()))
    print(f"3D view: mesh {m[0]} v{m[1]['map_version']} {m[1]['num_vertices']} vertices, "
          f"{m[1]['num_tags']} tags; poses/s " +
          ", ".join(f"{t} {v:.1f}" for t, v in summary["3d"]["poses_per_s"].items()) +
          f"; publish -> browser p50 {summary['3d']['latency_ms'][0]:.1f} ms, "
          f"p99 {summary['3d']['latency_ms'][1]:.1f} ms")
    for t in tools:
        a = summary["ar-" + t]
        print(f"AR view {t}: {a['fps']:.1f} frames/s drawn, {a['last']['width']}x{a['last']['height']}")
    with open(os.path.join(out, "web-summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
