#!/usr/bin/python3
"""Runs a client command against a real kerfd on loopback and checks its output.

kerfd gets an orbit tool "drill" (30 fps, beam "auto" from tags 1 2 3), a
tool "saw" and a plain store with beam-7 (a 1 m box mesh + its tag ids), on
--domain with the loopback Cyclone configuration. The command's stdout must
match every --expect regex (one line each); exit 0 when it did and the
command exited 0. Used by the C# example test and the .deb test.

  with_kerfd.py --kerfd PATH --domain N [--expect REGEX]... -- COMMAND ARGS...
"""
import argparse
import os
import pathlib
import re
import signal
import subprocess
import sys
import tempfile

BOX_VERTICES = [(x, y, z) for x in (-0.5, 0.5) for y in (-0.05, 0.05) for z in (-0.05, 0.05)]
BOX_TRIANGLES = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
                 (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]


def write_store(store):
    store.mkdir(parents=True, exist_ok=True)
    lines = ["ply", "format ascii 1.0", f"element vertex {len(BOX_VERTICES)}",
             "property float x", "property float y", "property float z",
             f"element face {len(BOX_TRIANGLES)}", "property list uchar int vertex_indices",
             "end_header"]
    lines += [" ".join(str(c) for c in v) for v in BOX_VERTICES]
    lines += ["3 " + " ".join(str(i) for i in t) for t in BOX_TRIANGLES]
    (store / "beam-7.ply").write_text("\n".join(lines) + "\n")
    (store / "beam-7.ids").write_text("1 2 3\n")


def orbit_server_config(server_id, domain, store, source):
    """The test kerfd.yaml: tools "drill" and "saw" on orbits, the store."""
    return (f"server_id: {server_id}\nlog_level: info\nstatus_period_s: 0.2\n"
            f"dds: {{domain: {domain}, config: '{source / 'deploy/cyclonedds-loopback.xml'}'}}\n"
            f"store: '{store}'\n"
            "tools:\n"
            "  - {tool_id: drill, source: 'orbit:0.4', fps: 30, beam: auto, markers: [1, 2, 3]}\n"
            "  - {tool_id: saw, source: 'orbit:0.6', fps: 30, beam: '', markers: [1]}\n")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--kerfd", required=True)
    parser.add_argument("--domain", type=int, required=True)
    parser.add_argument("--config", help="use this kerfd.yaml instead of the test one")
    parser.add_argument("--expect", action="append", default=[])
    parser.add_argument("--timeout", type=float, default=90)
    parser.add_argument("command", nargs=argparse.REMAINDER)
    args = parser.parse_args()
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    source = pathlib.Path(__file__).resolve().parents[2]
    with tempfile.TemporaryDirectory(prefix="kerf-with-kerfd-") as work:
        work = pathlib.Path(work)
        config = pathlib.Path(args.config) if args.config else work / "kerfd.yaml"
        if not args.config:
            write_store(work / "store")
            config.write_text(orbit_server_config("kerfd-test", args.domain, work / "store", source))
        log = open(work / "kerfd.log", "w")
        kerfd = subprocess.Popen([args.kerfd, "--config", str(config)], stdout=log,
                                 stderr=subprocess.STDOUT)
        try:
            run = subprocess.run(command, capture_output=True, text=True, timeout=args.timeout)
        finally:
            kerfd.send_signal(signal.SIGTERM)
            try:
                kerfd.wait(10)
            except subprocess.TimeoutExpired:
                kerfd.kill()
            log.close()
        sys.stdout.write(run.stdout)
        sys.stderr.write(run.stderr)
        failed = False
        for pattern in args.expect:
            if not any(re.search(pattern, line) for line in run.stdout.splitlines()):
                print(f"with_kerfd: no output line matches {pattern!r}", file=sys.stderr)
                failed = True
        if run.returncode != 0 or failed:
            print(f"with_kerfd: exit {run.returncode}; kerfd log:", file=sys.stderr)
            sys.stderr.write((work / "kerfd.log").read_text())
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
