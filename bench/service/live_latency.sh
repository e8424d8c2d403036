#!/usr/bin/env bash
# The demo's live tool phase under load, per scheduling variant: kerfd with
# the demo's drill and saw (30 fps, preloaded, tracking the demo's stored
# beam) while CPU hogs run beside it; kerf watch measures exposure -> client
# latency of the tracked poses and the tools' rates. Writes one table row per
# variant (docs/benchmarks/service.md, "Under load").
#
#   usage: bench/service/live_latency.sh DEMO_OUT [BUILD_DIR]
#     DEMO_OUT   the output folder of a finished demo run (renders + store),
#                e.g. out/demo after `make demo`
#   HOGS=2       CPU hog processes beside kerfd (stress-ng --cpu, bounded)
#   SECONDS_=20  seconds measured per variant
#   VARIANTS="nice0 nice-5 rr1"   tool priorities: nice N or SCHED_RR N
#   DOMAIN=78
set -euo pipefail
OUT=$(cd "${1:?usage: live_latency.sh DEMO_OUT [BUILD_DIR]}" && pwd)
BUILD=${2:-build/release}
HERE=$(cd "$(dirname "$0")/../.." && pwd)
KERF="$BUILD/tools/kerf/kerf"
KERFD="$BUILD/server/service/kerfd/kerfd"
HOGS=${HOGS:-2}
SECS=${SECONDS_:-20}
VARIANTS=${VARIANTS:-"nice0 nice-5 rr1"}
DOMAIN=${DOMAIN:-78}
export CYCLONEDDS_URI="file://$HERE/deploy/cyclonedds-loopback.xml"
WORK=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$WORK"' EXIT

tool() {  # tool ID CLIP
  cat <<EOF
  - {tool_id: $1, source: '$OUT/$2/frames', fps: 30, calibration: '$OUT/$2/calib.yml',
     family: stag-hd11, tag_size: 0.020, preload: true, beam: demo-beam}
EOF
}
printf '%-8s %-5s %-26s %-26s %s\n' variant hogs "drill tracked fps p50/p99" "saw tracked fps p50/p99" "load average"
for v in $VARIANTS; do
  nice=0
  rt=0
  case $v in
    nice*) nice=${v#nice} ;;
    rr*) rt=${v#rr} ;;
    *) echo "unknown variant $v" >&2; exit 2 ;;
  esac
  {
    echo "server_id: bench-live"
    echo "dds: {domain: $DOMAIN, config: '$HERE/deploy/cyclonedds-loopback.xml'}"
    echo "store: '$OUT/store'"
    echo "status_period_s: 1.0"
    echo "scheduling: {tool_nice: $nice, tool_realtime: $rt}"
    echo "tools:"
    tool drill drill
    tool saw saw
  } >"$WORK/kerfd.yaml"
  hog_pid=""
  if [[ $HOGS -gt 0 ]]; then
    stress-ng --cpu "$HOGS" --timeout $((SECS + 120))s --quiet &
    hog_pid=$!
  fi
  "$KERFD" --config "$WORK/kerfd.yaml" --run-for $((SECS + 120)) >"$WORK/kerfd-$v.log" 2>&1 &
  kerfd_pid=$!
  # Preloading the clips and the first relocalisation are not measured.
  "$KERF" watch --domain "$DOMAIN" --tool drill --count 30 --duration 90 --wait 60 >/dev/null 2>&1 || true
  "$KERF" watch --domain "$DOMAIN" --duration "$SECS" --wait 10 >"$WORK/watch-$v.txt" 2>/dev/null || true
  load=$(cut -d' ' -f1-3 /proc/loadavg)
  kill -TERM $kerfd_pid 2>/dev/null || true
  wait $kerfd_pid 2>/dev/null || true
  if [[ -n $hog_pid ]]; then kill $hog_pid 2>/dev/null || true; wait $hog_pid 2>/dev/null || true; fi
  row=$(/usr/bin/python3 - "$WORK/watch-$v.txt" <<'PY'
import sys
rows = {}
for line in open(sys.argv[1]):
    f = line.split()
    if line.startswith("#") or len(f) < 15:
        continue
    rows.setdefault(f[0], []).append((float(f[5]), f[4], float(f[-1])))
out = []
for tool in ("drill", "saw"):
    got = rows.get(tool, [])
    ok = sorted(x[2] for x in got if x[1] == "ok")
    if not ok:
        out.append("%-26s" % "no tracked poses")
        continue
    span = max(x[0] for x in got) - min(x[0] for x in got)
    pct = lambda q: ok[min(len(ok) - 1, int(q * len(ok)))]
    out.append("%-26s" % ("%d/%d %.1f %.1f/%.1f" % (len(ok), len(got), (len(got) - 1) / span if span else 0, pct(0.5), pct(0.99))))
print(" ".join(out))
PY
)
  printf '%-8s %-5s %s %s\n' "$v" "$HOGS" "$row" "$load"
  grep -h "refused\|cannot set" "$WORK/kerfd-$v.log" | head -n 2 | sed 's/^/    /' || true
done
