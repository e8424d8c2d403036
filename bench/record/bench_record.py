#!/usr/bin/python3
"""Recording benchmark: what kerfd's `record:` costs per tool and what it
does to tool latency. kerfd replays the synthetic workshop with 4 image tools
(the drill and saw clips, two tools each, 1280x720, 30 fps, tracked against
the store's map) for --seconds, once without recording and once per
recording mode (JPEG at each --quality, PNG). Per run:

  - kerfd CPU (user+system of the process, /proc/PID/stat) and the
    recorder thread's own CPU ("kerf-record": encoding + SQLite) over the window,
  - MB per minute written (the bag's .db3 size over the recorded time span),
  - frames recorded vs dropped (queue full) and write failures (kerf bag info),
  - tool latency exposure -> publish, p99 per tool: the median over the run
    of each kerf/status sample's latency_p99_ms (recorded by a `kerf record
    --topics /kerf/status` client, the same in every run).

  /usr/bin/python3 bench/record/bench_record.py [--build build/release]
      [--seconds 30] [--quality 80,95] [--json out.json]

The load average is printed next to every row: on a shared machine every
figure is "loaded". Quiet figures: run it on an idle machine."""
import argparse
import glob
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.abspath(os.path.join(HERE, "../.."))
TOOLS = [("drill", "drill"), ("saw", "saw"), ("drill2", "drill"), ("saw2", "saw")]


def cpu_seconds(pid, tid=None):
    path = f"/proc/{pid}/task/{tid}/stat" if tid else f"/proc/{pid}/stat"
    fields = open(path).read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def recorder_thread(pid):
    for task in glob.glob(f"/proc/{pid}/task/*"):
        try:
            if open(os.path.join(task, "comm")).read().strip() == "kerf-record":
                return os.path.basename(task)
        except OSError:
            pass
    return None


def run(args, work, mode, quality):
    env = dict(os.environ, CYCLONEDDS_URI="file://" + os.path.join(SOURCE, "deploy/cyclonedds-loopback.xml"))
    out = os.path.join(work, f"run-{mode}{quality or ''}")
    os.makedirs(out, exist_ok=True)
    fixture = os.path.join(work, "workshop")
    cfg = os.path.join(out, "kerfd.yaml")
    with open(cfg, "w") as f:
        f.write(f"server_id: kerfd-bench\nstatus_period_s: 0.5\nstore: {fixture}/store\n"
                f"dds: {{domain: {args.domain}, config: '{SOURCE}/deploy/cyclonedds-loopback.xml'}}\n")
        if mode != "off":
            f.write(f"record: {{path: {out}, session: bag, image_format: {mode}, "
                    f"jpeg_quality: {quality or 90}}}\n")
        f.write("tools:\n")
        for tool, clip in TOOLS:
            f.write(f"  - {{tool_id: {tool}, source: '{fixture}/{clip}/frames', fps: 30, "
                    f"calibration: '{fixture}/{clip}/calib.yml', family: stag-hd11, tag_size: 0.020, "
                    f"preload: true, beam: demo-beam}}\n")
    kerfd = subprocess.Popen([os.path.join(args.build, "server/service/kerfd/kerfd"), "--config", cfg],
                             env=env, stdout=open(os.path.join(out, "kerfd.log"), "w"), stderr=subprocess.STDOUT)
    time.sleep(args.warmup)
    status_bag = os.path.join(out, "status")
    client = subprocess.Popen([os.path.join(args.build, "tools/kerf/kerf"), "record", "-o", status_bag,
                               "--topics", "/kerf/status", "--domain", str(args.domain)],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    tid = recorder_thread(kerfd.pid)
    t0, cpu0 = time.monotonic(), cpu_seconds(kerfd.pid)
    rec0 = cpu_seconds(kerfd.pid, tid) if tid else 0.0
    load0 = os.getloadavg()[0]
    time.sleep(args.seconds)
    wall = time.monotonic() - t0
    cpu = cpu_seconds(kerfd.pid) - cpu0
    rec = (cpu_seconds(kerfd.pid, tid) - rec0) if tid else 0.0
    load1 = os.getloadavg()[0]
    client.terminate()
    client.wait(30)
    kerfd.terminate()
    kerfd.wait(120)
    row = {"mode": mode if mode != "jpeg" else f"jpeg q{quality}", "seconds": round(wall, 1),
           "load": round((load0 + load1) / 2, 1), "kerfd_cpu_percent": round(100 * cpu / wall, 1),
           "recorder_cpu_percent": round(100 * rec / wall, 1),
           "recorder_cpu_percent_per_tool": round(100 * rec / wall / len(TOOLS), 1)}
    # Latency p99 per tool from the status samples.
    sys.path.insert(0, os.path.join(SOURCE, "tests/record"))
    import read_bag
    messages, _ = read_bag.read_bag(status_bag)
    p99 = {}
    for _, _, _, value in messages:
        for t in value["tools"]:
            if t["latency_p99_ms"] > 0:
                p99.setdefault(t["tool_id"], []).append(t["latency_p99_ms"])
    row["latency_p99_ms"] = {k: round(statistics.median(v), 1) for k, v in sorted(p99.items())}
    if mode != "off":
        bag = os.path.join(out, "bag")
        info = json.loads(subprocess.run([os.path.join(args.build, "tools/kerf/kerf"), "bag", "info", bag,
                                          "--json"], capture_output=True, text=True, check=True).stdout)
        size = sum(os.path.getsize(p) for p in glob.glob(os.path.join(bag, "*.db3*")))
        frames = sum(t["count"] for t in info["topics"] if t["type"] == "sensor_msgs/msg/CompressedImage")
        row.update({"mb_per_min": round(size / 1e6 / max(info["duration_s"], 1e-9) * 60, 1),
                    "mb_per_min_per_tool": round(size / 1e6 / max(info["duration_s"], 1e-9) * 60 / len(TOOLS), 1),
                    "frames_recorded": frames, "dropped": info["dropped"],
                    "write_failures": info["write_failures"]})
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(SOURCE, "build/release"))
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--warmup", type=float, default=8.0, help="seconds before measuring (preload, relocalize)")
    ap.add_argument("--quality", default="80,95")
    ap.add_argument("--domain", type=int, default=97)
    ap.add_argument("--json")
    ap.add_argument("--work", default=None)
    args = ap.parse_args()
    args.build = os.path.abspath(args.build)
    work = args.work or tempfile.mkdtemp(prefix="kerf-bench-record-")
    fixture = os.path.join(work, "workshop")
    if not os.path.exists(os.path.join(fixture, "store")):
        subprocess.run([os.path.join(args.build, "tests/web/kerf-web-fixture"), "render", fixture,
                        "--frames", "30"], check=True, stdout=subprocess.DEVNULL)
    rows = [run(args, work, "off", None)]
    for q in [int(x) for x in args.quality.split(",") if x]:
        rows.append(run(args, work, "jpeg", q))
    rows.append(run(args, work, "png", None))
    print(f"{'mode':<10}{'load':>6}{'kerfd CPU %':>13}{'rec CPU %':>11}{'/tool':>7}{'MB/min':>8}{'/tool':>7}"
          f"{'frames':>8}{'dropped':>9}  latency p99 ms per tool")
    for r in rows:
        print(f"{r['mode']:<10}{r['load']:>6}{r['kerfd_cpu_percent']:>13}{r['recorder_cpu_percent']:>11}"
              f"{r['recorder_cpu_percent_per_tool']:>7}{r.get('mb_per_min', 0):>8}{r.get('mb_per_min_per_tool', 0):>7}"
              f"{r.get('frames_recorded', 0):>8}{r.get('dropped', 0):>9}  {r['latency_p99_ms']}")
    if args.json:
        json.dump(rows, open(args.json, "w"), indent=2)


if __name__ == "__main__":
    main()
