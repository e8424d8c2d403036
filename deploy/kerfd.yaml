# kerfd configuration: the commented example. Relative paths are resolved
# against this file's folder. Run:  kerfd --config deploy/kerfd.yaml
# (kerfd --check-config validates a file and exits).

# Unique name of this server on the DDS domain (kerf/status key).
server_id: kerfd

# debug | info | notice | warning | error. Logs go to stderr; under systemd
# each line carries its priority for journald.
log_level: info

dds:
  # DDS domain id (0..230). Clients must use the same one. Omit for Cyclone's
  # default (0, or whatever CYCLONEDDS_URI's configuration says).
  domain: 0
  # Cyclone DDS XML configuration; becomes CYCLONEDDS_URI for this process.
  # The loopback one keeps all traffic on this machine; for a workshop network
  # use your interface (and cyclonedds-secure.xml for DDS Security).
  config: cyclonedds-loopback.xml

# Publish rt/tf and rt/kerf/<tool>/pose for ROS 2 (no bridge needed).
ros2: true

# The per-beam store: a MapStore folder (catalog.sqlite + versioned maps, as
# `kerf maps` manages it: image sources track its current maps), or a plain
# folder of <beam_id>.ply meshes (+ optional <beam_id>.ids with the beam's
# tag ids for "auto") for pose-only sources.
store: /var/lib/kerf/store

# kerf/status period, seconds.
status_period_s: 1.0

# Live mapping (the start-mapping request) uses hybrid ORB keypoints as
# `kerf map` does: they carry tracking over stretches of beam without tags
# and are saved with the map. false = markers only (less CPU per frame).
mapping_keypoints: true

# Thread priorities (docs/protocol.md, "Under load"): the tools' capture and
# processing threads first, live mapping and map finishing below them.
scheduling:
  # nice of the tools' threads; a negative value needs CAP_SYS_NICE or
  # RLIMIT_NICE (deploy/systemd/kerfd.service sets LimitNICE=-5). Refused:
  # they run at 0 and the log says so.
  tool_nice: -5
  # SCHED_RR priority of the tools' threads (0: off). Ahead of everything
  # else on the machine, whatever its load; needs CAP_SYS_NICE or
  # RLIMIT_RTPRIO (systemd: LimitRTPRIO=1).
  tool_realtime: 0
  # Mapping sessions and map finishing: SCHED_BATCH at this nice (>= tool_nice).
  mapping_nice: 5
  # Frames waiting for a live mapping session; when it falls behind, the ones
  # that add the least view are left out. Memory: a live 1280x720 camera's
  # frames are 2.8 MB each.
  mapping_queue: 64

# The workshop screen: a web app served by kerfd (3D view, AR view per tool
# camera, status and requests), opened from a browser on any device with
# nothing to install (docs/web.md). Off when this section is absent.
web:
  # host:port. Loopback by default: only this machine. Any other address
  # (0.0.0.0, the workshop LAN) needs token_file; use TLS there too.
  listen: 127.0.0.1:8080
  # A file with the access token (one line, >= 16 characters, e.g.
  # `openssl rand -hex 24 > /etc/kerf/web-token`). Open the page once as
  # http(s)://HOST:PORT/?token=TOKEN (it then sets a cookie); scripts send
  # "Authorization: Bearer TOKEN". Without it a client gets nothing (401).
  token_file: ""
  # TLS: PEM certificate (chain) and key; both or neither.
  tls: {certificate: "", key: ""}
  ar_fps: 15            # AR view frames per second per tool (JPEG, drawn off the tracking threads)
  jpeg_quality: 80      # 1..100
  ar_max_width: 1280    # AR frames wider than this are scaled down
  max_clients: 8        # browsers at once; more are refused

# Recording (docs/formats.md "Recordings"): kerfd records its own session —
# every DDS sample it writes and the camera frames it tracked, which no
# client sees — into a ROS 2 bag (rosbag2 sqlite3) that `ros2 bag`,
# Foxglove, `kerf bag info`, `kerf replay`, `kerf eval poses --est bag:...`
# and the `bag:SESSION:TOOL` image source open. Remove the section to turn
# recording off. A full disk is reported on kerf/recording; tracking goes on.
#record:
#  path: /var/lib/kerf/recordings  # one folder per session below it
#  session: ""            # "" = kerfd-YYYYmmdd-HHMMSS (UTC); never overwritten
#  images: true           # frames of every image tool, false, or a list: [drill]
#  image_format: jpeg     # jpeg | png (lossless: re-tracking is bit-exact)
#  jpeg_quality: 90
#  max_file_mb: 0         # a new .db3 past this size (0 = never)
#  max_file_duration_s: 0 # ... or after this long (0 = never)
#  queue_mb: 256          # frames waiting for the encoder (raw size); more are dropped and counted

tools:
  # One pipeline (capture -> detect -> track -> publish) per tool, each on
  # its own threads.
  - tool_id: drill            # [A-Za-z0-9_.-], unique; also the ROS 2 frame kerf_tool_drill
    # Pose-only sources: orbit[:RADIUS_M] (synthetic motion around the beam
    # origin), tum:FILE (replays a TUM trajectory of T_beam_camera). Image
    # sources (tracked with the marker tracker against the store's maps; need
    # calibration): v4l2:/dev/videoN, a video file, an image folder, or a
    # registered scheme such as synthetic:SCENE.json or bag:SESSION:TOOL (a
    # recording's frames, keeping their recorded exposure times).
    source: orbit:0.5
    fps: 30                   # frames per second (replays and synthetic sources)
    calibration: ""           # OpenCV FileStorage YAML (image sources)
    family: stag-hd11         # marker family of the beams' stripes
    tag_size: 0.020           # metres, side of the detected square
    beam: auto                # tracked at start: "" (wait for a request), auto, or a beam id
    markers: [1, 2, 3]        # tags a pose-only source reports as seen (for "auto")
    queue: 2                  # frames buffered between capture and tracking (drop oldest)
    # Image folders and video files only: decode every frame once when the
    # source opens and replay it from memory (looping replays decode nothing
    # again). For benchmarks and demos that replay recorded 1280x720 clips at
    # 30 fps, where PNG decoding would cost more CPU than the tracking being
    # measured. Memory: frames x width x height x 3 bytes (2.8 MB a frame).
    preload: false
  - tool_id: saw
    source: tum:/var/lib/kerf/saw.tum
    fps: 30
    beam: ""
