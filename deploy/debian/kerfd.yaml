# kerfd configuration installed by the kerf package (/etc/kerf/kerfd.yaml).
# `systemctl restart kerfd` after editing; `kerfd --config /etc/kerf/kerfd.yaml
# --check-config` validates it. The full commented example with every option
# is /usr/share/doc/kerf/ (docs/protocol.md, "kerfd.yaml").
#
# Out of the box kerfd serves one synthetic tool ("demo", an orbit around the
# beam origin) and the workshop screen on loopback only, so `kerf watch`, the
# client SDKs and a browser can be tried at once. Replace it with your cameras (see the example below).

server_id: kerfd
log_level: info

dds:
  domain: 0
  # Loopback only (nothing leaves this machine). For a workshop network use a
  # Cyclone configuration for your interface (and DDS Security).
  config: cyclonedds-loopback.xml

ros2: true

# The per-beam store, as `kerf maps` manages it. systemd creates
# /var/lib/kerf (StateDirectory); removing the package leaves it alone.
store: /var/lib/kerf/store

status_period_s: 1.0

# The workshop screen (3D view, AR view per tool, status and requests) at
# http://127.0.0.1:8080/ on this machine (docs/web.md; three.js comes from
# Debian's libjs-three). Any other address needs a token_file (and TLS):
#   listen: 0.0.0.0:8080
#   token_file: /etc/kerf/web-token   # openssl rand -hex 24 > /etc/kerf/web-token
#   tls: {certificate: /etc/kerf/web.pem, key: /etc/kerf/web.key}
web:
  listen: 127.0.0.1:8080
mapping_keypoints: true

tools:
  - tool_id: demo
    source: orbit:0.5
    fps: 30
    beam: auto                 # the store's beam with tags 1, 2, 3 (if any)
    markers: [1, 2, 3]
  # A tool camera:
  # - tool_id: drill
  #   source: v4l2:/dev/video0
  #   fps: 30
  #   calibration: /etc/kerf/drill.yml   # OpenCV/TSLAM YAML, ROS camera_info or Kalibr
  #   family: stag-hd11
  #   tag_size: 0.020
  #   beam: auto
