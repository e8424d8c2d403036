#!/usr/bin/env bash
# The README's main job: the whole Kerf workflow on the built-in synthetic
# workshop, on one machine, no hardware, DDS on loopback only.
#
#   1. render a mapping sweep and two tool cameras (drill, saw) of one jointed
#      beam (a cross-lap and a half-lap; tags on all four long faces and on the
#      joint faces: the built-in scenes workshop-joint-mapping/-drill/-saw)
#   2. map the beam (marker SLAM + global bundle adjustment)
#   3. reconstruct its mesh and score it against the rendered solid
#   4. store map + mesh as a new version in a per-beam store
#   5. track both tool cameras against the stored map; score against ground truth
#   6. start kerfd on loopback (drill and saw at 30 fps, a mapping camera at 15); map the
#      beam again through the request API (start/finish mapping: BA, mesh, new
#      store version, mesh published); relocalize both tools with "auto" beam
#      identification from the store's tag ownership, and stream poses to two
#      clients: kerf watch (fps, capture -> client latency, live accuracy
#      against the rendered ground truth) and kerf-monitor (the beam's contours
#      and the tool cameras in a 3D view, written as a video and a picture);
#      kerfd also serves the workshop screen (web view: 3D, AR per tool,
#      status) on loopback: its URL is printed, and a headless Chromium
#      takes web-3d.png and web-ar-<tool>.png from it; kerfd records the
#      live phase (poses, meshes, status, the drill's and saw's frames) as a
#      ROS 2 bag: out/demo/recordings/live
#   7. print a summary; exit non-zero if any step failed
#
#   usage: tools/demo/run-demo.sh [BUILD_DIR]      (default build/release)
#   KERF_DEMO_OUT     output folder (default out/demo)
#   KERF_DEMO_STREAM  seconds of live streaming (default 12)
#   KERF_DEMO_HOG     CPU hogs beside the live phase (step 6; default 0): that
#                     many busy processes at nice 0 (stress-ng --cpu N when
#                     installed), bounded by a timeout and stopped with the
#                     step - the demo must pass with them (#13, "Under load")
set -euo pipefail

BUILD=${1:-build/release}
OUT=${KERF_DEMO_OUT:-out/demo}
STREAM_S=${KERF_DEMO_STREAM:-12}
HOGS=${KERF_DEMO_HOG:-0}
HERE=$(cd "$(dirname "$0")/../.." && pwd)
KERF="$BUILD/tools/kerf/kerf"
KERFD="$BUILD/server/service/kerfd/kerfd"
MONITOR="$BUILD/client-sdk/examples/monitor/kerf-monitor"
for exe in "$KERF" "$KERFD" "$MONITOR"; do
  if [[ ! -x "$exe" ]]; then
    echo "demo: $exe not found or not executable (build first: make build)" >&2
    exit 2
  fi
done
export CYCLONEDDS_URI="file://$HERE/deploy/cyclonedds-loopback.xml"
# A domain of its own so a kerfd already running on this machine is not mixed in.
DOMAIN=${KERF_DEMO_DOMAIN:-77}

rm -rf "$OUT"
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
LOG="$OUT/logs"
mkdir -p "$LOG"
T0=$(date +%s)

step() { printf '\n== demo [%3ds] %s\n' "$(($(date +%s) - T0))" "$*"; }
fail() {
  echo "demo: FAILED: $*" >&2
  exit 1
}
json() {  # json FILE EXPR  (python3 is part of Debian's base; only for the summary)
  python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print($2)" "$1"
}

step "1/7 render the synthetic workshop: a jointed beam, mapping sweep, drill and saw cameras"
render() {  # render CLIP SCENE ARGS...: kerf synth a built-in scene into $OUT/CLIP
  local clip=$1 scene=$2
  shift 2
  "$KERF" synth --builtin "$scene" -o "$OUT/$clip" "$@" >"$LOG/synth-$clip.log" 2>&1 ||
    fail "kerf synth $scene (see $LOG/synth-$clip.log)"
}
# Two renders at a time (two cores): the sweep and the drill, then the saw.
# A failed background render has printed its reason: just stop.
render mapping workshop-joint-mapping --every 2 &
p1=$!
render drill workshop-joint-drill --max-frames 60 &
p2=$!
wait $p1 || exit 1
render saw workshop-joint-saw --max-frames 60
wait $p2 || exit 1
for s in mapping drill saw; do
  echo "  $s: $(find "$OUT/$s/frames" -name '*.png' | wc -l) frames -> $OUT/$s"
done

step "2/7 map the beam from the mapping sweep"
"$KERF" map --input "$OUT/mapping/frames" --calib "$OUT/mapping/calib.yml" \
  --family stag-hd11 --tag-size 0.020 --beam-id demo-beam -o "$OUT/beam.kmap" \
  --trajectory "$OUT/mapping-trajectory.tum" >"$LOG/map.log" 2>&1 ||
  fail "kerf map (see $LOG/map.log)"
tail -n 3 "$LOG/map.log" | sed 's/^/  /'
"$KERF" map eval "$OUT/beam.kmap" --gt-markers "$OUT/mapping/gt_markers.yml" --json >"$OUT/map-eval.json" 2>"$LOG/map-eval.log" || fail "kerf map eval (see $LOG/map-eval.log)"

step "3/7 reconstruct the beam mesh and compare it with the rendered solid"
# Tags on all four long faces and the joint faces: only the untagged end grain
# is closed at the outermost tags (reported as inferred faces).
"$KERF" reconstruct "$OUT/beam.kmap" -o "$OUT/beam.ply" --report "$OUT/reconstruct.json" \
  --render "$OUT/beam.png" >"$LOG/reconstruct.log" 2>&1 ||
  fail "kerf reconstruct (see $LOG/reconstruct.log)"
# The map's frame is not the renderer's beam frame: align coarsely (centroid
# and axes), then ICP, as the paper's E_r does.
"$KERF" eval mesh --est "$OUT/beam.ply" --gt "$OUT/mapping/gt_mesh.ply" --align coarse \
  --json "$OUT/mesh-eval.json" >"$LOG/eval-mesh.log" 2>&1 || fail "kerf eval mesh (see $LOG/eval-mesh.log)"

step "4/7 store map + mesh as a new version of beam 'demo-beam'"
STORE="$OUT/store"
"$KERF" maps --store "$STORE" add demo-beam "$OUT/beam.kmap" --mesh "$OUT/beam.ply" \
  >"$LOG/maps-add.log" 2>&1 || fail "kerf maps add (see $LOG/maps-add.log)"
"$KERF" maps --store "$STORE" list | sed 's/^/  /'

step "5/7 track the drill and saw cameras against the stored map"
track_offline() {  # track_offline TOOL: kerf track + kerf eval poses on $OUT/TOOL
  local tool=$1
  "$KERF" track --map "$OUT/beam.kmap" --input "$OUT/$tool/frames" --calib "$OUT/$tool/calib.yml" \
    --timestamps "$OUT/$tool/gt_poses.tum" -o "$OUT/$tool.tum" --stats "$OUT/$tool-stats.json" \
    --overlay "$OUT/$tool-overlay.mp4" --mesh "$OUT/beam.ply" -q >"$LOG/track-$tool.log" 2>&1 ||
    fail "kerf track $tool (see $LOG/track-$tool.log)"
  "$KERF" eval poses --est "$OUT/$tool.tum" --gt "$OUT/$tool/gt_poses.tum" \
    --json "$OUT/$tool-eval.json" >"$LOG/eval-$tool.log" 2>&1 || fail "kerf eval poses $tool (see $LOG/eval-$tool.log)"
}
track_offline drill
track_offline saw

step "6/7 kerfd on loopback: map through the request API, relocalize (auto), stream to a client"
kerfd_tool() {  # kerfd_tool ID CLIP FPS BEAM: one kerfd tool replaying $OUT/CLIP
  cat <<EOF
  - tool_id: $1
    source: $OUT/$2/frames
    fps: $3
    calibration: $OUT/$2/calib.yml
    family: stag-hd11
    tag_size: 0.020
    preload: true
    beam: $4
EOF
}
{
  cat <<EOF
# Written by tools/demo/run-demo.sh
server_id: kerfd-demo
log_level: info
dds:
  domain: $DOMAIN
  config: $HERE/deploy/cyclonedds-loopback.xml
ros2: true
store: $STORE
status_period_s: 1.0
web:
  listen: ${KERF_DEMO_WEB:-127.0.0.1:0}
# The live phase is recorded as a ROS 2 bag (docs/formats.md "Recordings").
record:
  path: $OUT/recordings
  session: live
  images: [drill, saw]
  jpeg_quality: 80
tools:
EOF
  kerfd_tool drill drill 30 auto
  kerfd_tool saw saw 30 auto
  kerfd_tool mapper mapping 15 '""' # no beam: it maps one on request
} >"$OUT/kerfd.yaml"
# Bounded CPU hogs beside the live phase (KERF_DEMO_HOG): they stop by
# themselves after the step's longest possible run, and when the step ends.
HOG_PIDS=()
HOG_S=$((STREAM_S + 600))
start_hogs() {
  [[ $HOGS -gt 0 ]] || return 0
  if command -v stress-ng >/dev/null; then
    stress-ng --cpu "$HOGS" --timeout "${HOG_S}s" --quiet >"$LOG/hogs.log" 2>&1 &
    HOG_PIDS+=($!)
  else
    for _ in $(seq "$HOGS"); do
      timeout "$HOG_S" sh -c 'while :; do :; done' &
      HOG_PIDS+=($!)
    done
  fi
  echo "  $HOGS CPU hogs beside kerfd (at most ${HOG_S} s), load average $(cut -d' ' -f1-3 /proc/loadavg)"
}
stop_hogs() {
  [[ ${#HOG_PIDS[@]} -gt 0 ]] || return 0
  kill "${HOG_PIDS[@]}" 2>/dev/null || true
  wait "${HOG_PIDS[@]}" 2>/dev/null || true
  HOG_PIDS=()
}
start_hogs
# --run-for is only a ceiling (the demo stops kerfd itself): a loaded machine
# takes minutes to map and reconstruct.
"$KERFD" --config "$OUT/kerfd.yaml" --run-for $((STREAM_S + 600)) >"$LOG/kerfd.log" 2>&1 &
KERFD_PID=$!
trap 'kill $KERFD_PID 2>/dev/null || true; stop_hogs' EXIT
request() {  # request KIND ARGS...: one request; its reply goes to requests.txt
  local reply
  if ! reply=$("$KERF" request "$@" --domain "$DOMAIN" --wait 15 2>>"$LOG/requests.log"); then
    echo "$reply" >>"$OUT/requests.txt"
    echo "$reply" >&2
    fail "kerf request $* (see $LOG/requests.log, $LOG/kerfd.log)"
  fi
  echo "$reply" >>"$OUT/requests.txt"
  echo "$reply" | sed 's/^/  /'
}
wait_poses() {  # wait_poses TOOL N SECONDS: until TOOL has published N more poses
  "$KERF" watch --domain "$DOMAIN" --tool "$1" --count "$2" --duration "$3" --wait 15 \
    >"$LOG/wait-$1.txt" 2>>"$LOG/watch.log" || fail "kerf watch --tool $1 (see $LOG/watch.log)"
  local n
  n=$(grep -c "^$1 " "$LOG/wait-$1.txt" || true)
  [[ $n -ge $2 ]] || fail "$1 published $n of $2 poses within $3 s (see $LOG/kerfd.log)"
}
request list-beams
WEB_URL=$(grep -o 'serving the workshop screen on [^ ]*' "$LOG/kerfd.log" | awk '{print $NF}' | tail -n 1)
[[ -n $WEB_URL ]] || fail "kerfd did not start the web view (see $LOG/kerfd.log)"
echo "  web view: $WEB_URL  (3D ${WEB_URL}3d, AR ${WEB_URL}ar/drill ${WEB_URL}ar/saw, status ${WEB_URL}status)"
# The cameras decode their clips into memory first (preload): wait for the
# mapping camera to stream, then map one full sweep (180 frames; the mapping
# camera plays at 15 fps: the mapping worker detects every frame on one
# thread, and on a loaded 2-core machine a 30 fps sweep overflows its queue
# and thins the map).
wait_poses mapper 1 90
request start-mapping --tool mapper --beam demo-beam
wait_poses mapper 180 60
request finish-mapping --tool mapper
request relocalize --tool drill --beam auto
request relocalize --tool saw --beam auto
"$MONITOR" --domain "$DOMAIN" --wait 15 --duration "$STREAM_S" --fps 15 --video "$OUT/monitor.mp4" \
  --last "$OUT/monitor.png" --view "$OUT/monitor-view.json" >"$LOG/monitor.log" 2>&1 &
MONITOR_PID=$!
"$KERF" watch --domain "$DOMAIN" --wait 15 --duration "$STREAM_S" --status --give-up 10 \
  >"$OUT/watch.txt" 2>"$LOG/watch.log" || fail "kerf watch (see $LOG/watch.log, $LOG/kerfd.log)"
wait $MONITOR_PID || fail "kerf-monitor (see $LOG/monitor.log)"
tail -n 1 "$LOG/monitor.log" | sed 's/^/  /'
# The server's own view of the stream: does the machine keep up?
grep '^status ' "$LOG/watch.log" | tail -n 4 | sed 's/^/  /' || true
[[ $HOGS -gt 0 ]] && echo "  load average with $HOGS hogs: $(cut -d' ' -f1-3 /proc/loadavg)"
# The workshop screen as a person sees it: headless Chromium on the web view.
/usr/bin/python3 "$HERE/tools/demo/web_screenshots.py" "$WEB_URL" "$OUT" drill saw >"$LOG/web.log" 2>&1 ||
  fail "web view screenshots (see $LOG/web.log, $LOG/kerfd.log)"
sed 's/^/  /' "$LOG/web.log"
kill -TERM $KERFD_PID 2>/dev/null || true
wait $KERFD_PID || fail "kerfd did not shut down cleanly (see $LOG/kerfd.log)"
stop_hogs
trap - EXIT
BAG="$OUT/recordings/live"
"$KERF" bag info "$BAG" >"$OUT/recording-info.txt" 2>"$LOG/bag-info.log" ||
  fail "kerf bag info (see $LOG/bag-info.log)"

step "7/7 summary"
# Live accuracy: the poses kerf watch received, matched to the rendered ground
# truth by frame (the replay loops: frame = seq mod clip length; first
# occurrence of each frame), aligned and scored by kerf eval poses.
score_live() {  # score_live TOOL: its poses in watch.txt against the ground truth
  local tool=$1
  python3 - "$OUT/watch.txt" "$tool" "$OUT/$tool/gt_poses.tum" "$OUT/live-$tool.tum" <<'PY' ||
import sys
watch, tool, gt_path, out = sys.argv[1:]
gt = [l.split()[0] for l in open(gt_path) if l.strip() and not l.startswith("#")]
seen = {}
for line in open(watch):
    f = line.split()
    if line.startswith("#") or len(f) < 15 or f[0] != tool or f[4].lower() != "ok":
        continue
    frame = int(f[3]) % len(gt)
    seen.setdefault(frame, f[6:14])  # x y z qx qy qz qw markers
# TUM with exactly 8 columns; the tag count goes to the sidecar kerf eval reads.
with open(out, "w") as o, open(out[:-len(".tum")] + ".frames.csv", "w") as side:
    side.write("timestamp,markers_used\n")
    for frame in sorted(seen):
        o.write(gt[frame] + " " + " ".join(seen[frame][:7]) + "\n")
        side.write(gt[frame] + "," + seen[frame][7] + "\n")
sys.exit(0 if len(seen) > 3 else 1)
PY
    fail "live poses of $tool (too few tracked frames in $OUT/watch.txt)"
  "$KERF" eval poses --est "$OUT/live-$tool.tum" --gt "$OUT/$tool/gt_poses.tum" \
    --json "$OUT/live-$tool-eval.json" --no-plots >"$LOG/eval-live-$tool.log" 2>&1 ||
    fail "kerf eval poses (live $tool, see $LOG/eval-live-$tool.log)"
}
score_live drill
score_live saw
python3 - "$OUT" "$STREAM_S" <<'PY' || fail "summary (a tool received no tracked poses)"
import json, os, sys
out, stream_s = sys.argv[1], float(sys.argv[2])
def load(name):
    with open(os.path.join(out, name)) as f:
        return json.load(f)
ok = True
m = load("map-eval.json")
print(f"map          : {m['markers_mapped']} of {m['markers_truth']} tags mapped; corner error vs ground truth "
      f"RMS {m['corner_rms_mm']:.3f} mm, max {m['corner_max_mm']:.3f} mm")
r, e = load("reconstruct.json"), load("mesh-eval.json")
print(f"mesh         : watertight {r['watertight']}, {r['face_count']} faces ({r['inferred_faces']} inferred: "
      f"no tags on them), {r['time_ms']:.1f} ms; E_r {e['er_mm']:.3f} mm vs the rendered solid")
rows = {}
for line in open(os.path.join(out, "watch.txt")):
    if line.startswith("#") or not line.strip():
        continue
    f = line.split()
    rows.setdefault(f[0], []).append((float(f[5]), f[4], float(f[-1])))
print(f"{'tool':<13}{'offline vs ground truth (kerf track + kerf eval poses)':<62}live over DDS ({stream_s:.0f} s, kerfd -> kerf watch)")
for tool in ("drill", "saw"):
    sq = load(f"{tool}-eval.json")["sequence"]
    pe, re_ = sq["position_error_mm"], sq["rotation_error_deg"]
    offline = (f"pos {pe['mean']:.3f} mm (max {pe['max']:.3f}), rot {re_['mean']:.3f} deg, "
               f"CFV min {min(sq['cfv_percent']):.0f} %")
    got = rows.get(tool, [])
    tracked = [x for x in got if x[1].lower() not in ("lost", "mapping")]
    if not tracked:
        ok = False
        print(f"{tool:<13}{offline:<62}NO tracked poses received")
        continue
    lat = sorted(x[2] for x in got)
    pct = lambda q: lat[min(len(lat) - 1, int(q * len(lat)))]
    span = max(x[0] for x in got) - min(x[0] for x in got)
    fps = (len(got) - 1) / span if span > 0 else 0.0
    live = load(f"live-{tool}-eval.json")["sequence"]["position_error_mm"]
    live_rot = load(f"live-{tool}-eval.json")["sequence"]["rotation_error_deg"]
    print(f"{tool:<13}{offline:<62}{len(tracked)}/{len(got)} tracked, {fps:.1f} fps, "
          f"exposure->client p50 {pct(0.5):.1f} ms, p99 {pct(0.99):.1f} ms; "
          f"vs ground truth pos {live['mean']:.3f} mm (max {live['max']:.3f}), rot {live_rot['mean']:.3f} deg")
print("requests     : " + "; ".join(l.strip() for l in open(os.path.join(out, "requests.txt"))
                                  if l.strip() and not l.startswith(" ")))
finish = [l.strip() for l in open(os.path.join(out, "requests.txt")) if l.startswith("finish-mapping")]
if finish:
    print("live map     : " + finish[-1].split(" - ", 1)[-1])
print(f"wrote        : mesh {out}/beam.ply (picture {out}/beam.png); store {out}/store (kerfd's mapped version too)")
print(f"               overlay videos (kerf track --overlay) {out}/drill-overlay.mp4, {out}/saw-overlay.mp4")
print(f"               monitor (kerf-monitor: beam contours + tool cameras, 3D view) {out}/monitor.mp4, "
      f"last frame {out}/monitor.png")
print(f"               live poses {out}/watch.txt, logs {out}/logs")
sys.exit(0 if ok else 1)
PY
echo "recording    : $BAG (ROS 2 bag: kerf bag info, kerf replay, ros2 bag info; kerf track --input bag:$BAG:drill)"
grep -E "^(Duration|Messages|Dropped):" "$OUT/recording-info.txt" | sed 's/^/               /'
echo "web view     : $WEB_URL (3d, ar/drill, ar/saw, status; served while kerfd ran); headless Chromium"
echo "               screenshots $OUT/web-3d.png, $OUT/web-ar-drill.png, $OUT/web-ar-saw.png"
sed 's/^/               /' "$LOG/web.log"
step "done in $(($(date +%s) - T0)) s"
