#!/usr/bin/python3
"""Start-up time of the installed commands (issue #17: light commands <= 30 ms).

    bench_startup.py PREFIX [--runs 30]

PREFIX is an installed tree (`cmake --install build/release --prefix P`, or a
root the .deb was installed into with `dpkg --root`). Each command runs
--runs times; printed per command: wall-clock median and p90 and the CPU time
(user + system of the child, from getrusage) median, in milliseconds, with
the load average. Under load the wall clock includes waiting for a core:
the CPU time is the figure to compare (docs/benchmarks/install.md).
`kerf-engine` has every library the old single `kerf` binary linked, so its
rows are the "before" of the same commands.
"""
import argparse
import os
import pathlib
import resource
import statistics
import subprocess
import tempfile
import time


def measure(cmd, env, runs):
    walls, cpus = [], []
    for _ in range(runs):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        r = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        walls.append(time.perf_counter() - start)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
        if r.returncode != 0:
            raise SystemExit(f"{' '.join(cmd)} exited {r.returncode}")
    walls.sort()
    return (statistics.median(walls) * 1e3, walls[int(0.9 * (len(walls) - 1))] * 1e3,
            statistics.median(cpus) * 1e3)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("prefix", type=pathlib.Path)
    parser.add_argument("--runs", type=int, default=30)
    args = parser.parse_args()
    p = args.prefix.resolve()
    libdirs = [str(d) for d in (p / "lib", p / "lib/x86_64-linux-gnu", p / "usr/lib/x86_64-linux-gnu")
               if d.is_dir()]
    env = dict(os.environ, LD_LIBRARY_PATH=":".join(libdirs))
    binary = p / "bin" if (p / "bin/kerf").exists() else p / "usr/bin"
    engine = next(iter(sorted(p.glob("**/libexec/kerf/kerf-engine"))))
    store = tempfile.mkdtemp(prefix="kerf-bench-store-")
    commands = [
        ("kerf --help", [binary / "kerf", "--help"]),
        ("kerf --version", [binary / "kerf", "--version"]),
        ("kerf maps list", [binary / "kerf", "maps", "--store", store, "list"]),
        ("kerf track --help (execs kerf-engine)", [binary / "kerf", "track", "--help"]),
        ("kerf-engine maps list (before: every library)", [engine, "maps", "--store", store, "list"]),
        ("kerf-engine track --help", [engine, "track", "--help"]),
    ]
    load = os.getloadavg()
    print(f"# {args.runs} runs each, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, "
          f"{os.cpu_count()} cores")
    print(f"| command | wall median (ms) | wall p90 (ms) | CPU median (ms) |")
    print(f"|---|---|---|---|")
    for name, cmd in commands:
        wall, p90, cpu = measure([str(c) for c in cmd], env, args.runs)
        print(f"| `{name}` | {wall:.1f} | {p90:.1f} | {cpu:.1f} |")


if __name__ == "__main__":
    main()
