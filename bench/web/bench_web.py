#!/usr/bin/python3
"""Web view benchmark: pose publish -> browser receive latency (p50/p99), AR
view frame rate, and kerfd's CPU per browser, with 1, 2 and 4 headless
Chromium browsers on /ar/drill (each gets every tool's poses and the drill's
AR frames). kerfd replays the synthetic workshop (drill and saw, 1280x720,
30 fps, tracked against the store's map) with the web view on loopback.

  /usr/bin/python3 bench/web/bench_web.py [--build build/release] [--browsers 1,2,4]
      [--seconds 15] [--ar-fps 15] [--json out.json]

Latency uses the DDS sample's publish_time and the page's clock (same
machine). kerfd CPU is /proc/PID/stat user+system over the window, minus the
same window with no browser. Run on a quiet machine for quiet figures; the
load average is printed next to every row."""
import argparse
import json
import os
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "../../tests/web"))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(HERE, "../../build/release"))
    ap.add_argument("--browsers", default="1,2,4")
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--ar-fps", type=float, default=15.0)
    ap.add_argument("--domain", type=int, default=96)
    ap.add_argument("--json")
    ap.add_argument("--work", default=None, help="work folder (default: a temporary one)")
    ap.add_argument("--pose-only", action="store_true",
                    help="two orbit tools at 30 fps instead of the rendered cameras (no AR frames): "
                         "the pose path alone, not limited by tracking")
    args = ap.parse_args()
    os.environ["KERF_BUILD_DIR"] = os.path.abspath(args.build)
    os.environ.setdefault("KERF_SOURCE_DIR", os.path.abspath(os.path.join(HERE, "../..")))
    import kerf_web_testlib as lib

    work = args.work or tempfile.mkdtemp(prefix="kerf-web-bench-")
    if args.pose_only:
        tools, store, page = lib.orbit_tool("drill") + lib.orbit_tool("saw", radius=0.6), "", "3d"
    else:
        w = os.path.join(work, "workshop")
        info = lib.render_workshop(w, frames=60)
        tools, store, page = lib.image_tool("drill", w) + lib.image_tool("saw", w), info["store"], "ar/drill"
    rows = []
    with lib.Kerfd(os.path.join(work, "kerfd"), args.domain, tools, store=store,
                   web_extra=f"ar_fps: {args.ar_fps}") as k:
        time.sleep(3.0)  # preload and first tracking done
        load0 = os.getloadavg()[0]
        c0 = k.cpu_seconds()
        time.sleep(args.seconds)
        base = (k.cpu_seconds() - c0) / args.seconds
        print(f"kerfd alone: {base * 100:.1f} % of a core (load {load0:.1f})", flush=True)
        for n in [int(x) for x in args.browsers.split(",")]:
            drivers = [lib.chrome(1280, 800) for _ in range(n)]
            try:
                for d in drivers:
                    d.get(k.url + page)
                for d in drivers:
                    lib.wait_for(d, "kerf.stats.poses['drill'] > 5" +
                                 ("" if args.pose_only else " && kerf.ar.drawn >= 5"), timeout=90)
                time.sleep(2.0)
                start = [d.execute_script(
                    "return {lat: kerf.stats.latenciesMs.length, drawn: kerf.ar.drawn, "
                    "frames: kerf.stats.frames['drill'] || 0, poses: kerf.stats.poses['drill'] || 0}")
                    for d in drivers]
                load = os.getloadavg()[0]
                c0 = k.cpu_seconds()
                time.sleep(args.seconds)
                cpu = (k.cpu_seconds() - c0) / args.seconds
                lat, drawn, frames, poses = [], [], [], []
                for d, s in zip(drivers, start):
                    r = d.execute_script(
                        "return {lat: kerf.stats.latenciesMs.slice(arguments[0]), drawn: kerf.ar.drawn, "
                        "frames: kerf.stats.frames['drill'] || 0, poses: kerf.stats.poses['drill'] || 0, "
                        "status: kerf.stats.status}", s["lat"])
                    lat += r["lat"]
                    drawn.append((r["drawn"] - s["drawn"]) / args.seconds)
                    frames.append((r["frames"] - s["frames"]) / args.seconds)
                    poses.append((r["poses"] - s["poses"]) / args.seconds)
                    status = r["status"]
                lat.sort()
                q = lambda p: lat[min(len(lat) - 1, int(p * len(lat)))] if lat else float("nan")
                tool_fps = {t["tool_id"]: round(t["fps"], 1) for t in status["tools"]}
                row = {"browsers": n, "latency_p50_ms": round(q(0.5), 2), "latency_p99_ms": round(q(0.99), 2),
                       "latency_samples": len(lat), "ar_fps_drawn": [round(x, 1) for x in drawn],
                       "ar_fps_received": [round(x, 1) for x in frames],
                       "drill_poses_per_s": [round(x, 1) for x in poses],
                       "kerfd_cpu_percent": round(cpu * 100, 1),
                       "kerfd_cpu_per_browser_percent": round((cpu - base) * 100 / n, 1),
                       "tool_fps": tool_fps, "load_average": round(load, 1),
                       "encode_ms_p50": next((a["encode_ms_p50"] for a in status["web"]["ar"]
                                              if a["tool_id"] == "drill"), None)}
                rows.append(row)
                print(json.dumps(row), flush=True)
            finally:
                for d in drivers:
                    d.quit()
        result = {"kerfd_alone_cpu_percent": round(base * 100, 1), "load_average_alone": round(load0, 1),
                  "pose_only": args.pose_only,
                  "ar_fps_config": args.ar_fps, "seconds": args.seconds, "rows": rows,
                  "cpus": os.cpu_count()}
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    print("| browsers | pose publish -> browser p50 / p99 ms | AR fps drawn (each) | kerfd CPU | per browser | tools fps | load |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['browsers']} | {r['latency_p50_ms']} / {r['latency_p99_ms']} | "
              f"{', '.join(str(x) for x in r['ar_fps_drawn'])} | {r['kerfd_cpu_percent']} % | "
              f"{r['kerfd_cpu_per_browser_percent']} % | {r['tool_fps']} | {r['load_average']} |")


if __name__ == "__main__":
    main()
