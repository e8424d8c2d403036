#!/usr/bin/env bash
# The Debian package as a user gets it (docs/install.md, "How the package is
# tested"): `cpack` builds kerf_<version>_amd64.deb; its control fields and
# contents are checked; it is installed with `dpkg --root` into an empty
# throw-away root (a real dpkg installation with its own database; the root
# holds only a shell and ldconfig for the package's ldconfig scripts, which
# dpkg runs chrooted into it); the installed binaries run from there against
# this machine's
# libraries (the Debian dependencies); kerfd is started with the command line
# of the installed systemd unit and serves poses to the installed Python
# module; then the package is removed and purged and the store must remain.
set -euo pipefail
BUILD=$(cd "$1" && pwd)
SOURCE=$(cd "$2" && pwd)
DOMAIN=79
export PYTHONDONTWRITEBYTECODE=1
WORK=$(mktemp -d /tmp/kerf-deb-test.XXXXXX)
KERFD_PID=
NOTIFY_PID=
cleanup() {
  [ -n "$KERFD_PID" ] && kill "$KERFD_PID" 2>/dev/null || true
  [ -n "$NOTIFY_PID" ] && kill "$NOTIFY_PID" 2>/dev/null || true
  rm -rf "$WORK"
}
trap cleanup EXIT
fail() { echo "deb test: FAILED: $*" >&2; exit 1; }
step() { echo "== $*"; }

step "cpack"
(cd "$BUILD" && cpack -G DEB -B "$WORK/pkg" >"$WORK/cpack.log" 2>&1) || { cat "$WORK/cpack.log"; fail "cpack"; }
VERSION=$(sed -n 's/^project(Kerf VERSION \([0-9.]*\).*/\1/p' "$SOURCE/CMakeLists.txt")
DEB="$WORK/pkg/kerf_${VERSION}_amd64.deb"
[ -f "$DEB" ] || { ls "$WORK/pkg"; fail "no kerf_${VERSION}_amd64.deb"; }

step "control fields"
dpkg-deb -f "$DEB" Package Version Architecture Depends | tee "$WORK/control"
[ "$(dpkg-deb -f "$DEB" Package)" = kerf ] || fail "Package"
[ "$(dpkg-deb -f "$DEB" Version)" = "$VERSION" ] || fail "Version"
[ "$(dpkg-deb -f "$DEB" Architecture)" = amd64 ] || fail "Architecture"
DEPENDS=$(dpkg-deb -f "$DEB" Depends)
for dep in libddsc0debian libopencv-core406 libopencv-imgcodecs406 libprotobuf32 libsqlite3-0 libsystemd0 \
           libssl3 libstdc++6 libc6 python3-numpy "python3 (>= 3.11)" "python3 (<< 3.12)" libjs-three; do
  grep -q -- "$dep" <<<"$DEPENDS" || fail "Depends lacks $dep: $DEPENDS"
done
grep -q kerf_client <<<"$DEPENDS" && fail "Depends names the package's own library: $DEPENDS"
# The only maintainer scripts are CPack's ldconfig calls for the library.
dpkg-deb -e "$DEB" "$WORK/control.d"
for script in preinst prerm; do
  [ ! -e "$WORK/control.d/$script" ] || fail "the package has a $script"
done
for script in postinst postrm; do
  [ -e "$WORK/control.d/$script" ] || continue
  other=$(grep -vE '^[[:space:]]*(#.*|set -e|if \[ "\$1" = "(configure|remove)" \]; then|ldconfig|fi|)$' \
          "$WORK/control.d/$script" || true)
  [ -z "$other" ] || fail "$script does more than ldconfig: $other"
done
dpkg-deb -I "$DEB" conffiles | grep -qx /etc/kerf/kerfd.yaml || fail "kerfd.yaml is not a conffile"
# Depends against Debian itself: apt resolves the package's dependencies on
# this Debian 12 machine's package lists (a simulation: nothing installed),
# what `apt install ./kerf_<version>_amd64.deb` does on a fresh machine.
if command -v apt-get >/dev/null; then
  apt-get -s -o Debug::NoLocking=1 install "$DEB" >"$WORK/apt-s.log" 2>&1 ||
    { cat "$WORK/apt-s.log"; fail "apt cannot resolve the package's Depends"; }
  grep -q "^Inst kerf " "$WORK/apt-s.log" || { cat "$WORK/apt-s.log"; fail "apt would not install kerf"; }
  grep -q "^Remv " "$WORK/apt-s.log" && { cat "$WORK/apt-s.log"; fail "installing kerf would remove packages"; }
  echo "apt-get -s install: $(grep -c '^Inst ' "$WORK/apt-s.log") package(s) to install, dependencies resolved"
fi

step "contents"
dpkg-deb -c "$DEB" | awk '{print $6}' | sed 's|^\./||' >"$WORK/contents"
for f in usr/bin/kerf usr/bin/kerfd usr/bin/kerf-monitor usr/libexec/kerf/kerf-engine \
         "usr/lib/x86_64-linux-gnu/libkerf_client.so.${VERSION%.*}" usr/include/client-sdk/kerf_client.h \
         usr/include/client-sdk/client.h usr/lib/x86_64-linux-gnu/cmake/Kerf/KerfConfig.cmake \
         usr/lib/python3/dist-packages/kerf/__init__.py usr/lib/systemd/system/kerfd.service \
         etc/kerf/kerfd.yaml etc/kerf/cyclonedds-loopback.xml usr/share/man/man1/kerf.1 \
         usr/share/man/man1/kerfd.1 usr/share/man/man1/kerf-monitor.1 usr/share/doc/kerf/install.md \
         usr/share/kerf/web/index.html usr/share/kerf/web/app.js; do
  grep -qx "$f" "$WORK/contents" || fail "the package lacks /$f"
done
grep -q '^usr/lib/python3/dist-packages/kerf/_client.*\.so$' "$WORK/contents" || fail "no kerf/_client module"
grep -q '^var/' "$WORK/contents" && fail "the package ships files under /var (the store must not be packaged)"

step "dpkg --root install into an empty root"
ROOT="$WORK/root"
mkdir -p "$ROOT/var/lib/dpkg/info" "$ROOT/var/lib/dpkg/updates" "$ROOT/var/lib/dpkg/triggers"
touch "$ROOT/var/lib/dpkg/status" "$ROOT/var/lib/dpkg/available"
# What dpkg needs to run the ldconfig scripts chrooted into the root: a shell
# (dash and the C library) and ldconfig (static).
mkdir -p "$ROOT/bin" "$ROOT/sbin" "$ROOT/lib/x86_64-linux-gnu" "$ROOT/lib64" "$ROOT/etc"
cp -L /bin/sh "$ROOT/bin/sh"
cp -L /sbin/ldconfig "$ROOT/sbin/ldconfig"
cp -L /lib/x86_64-linux-gnu/libc.so.6 "$ROOT/lib/x86_64-linux-gnu/"
cp -L /lib64/ld-linux-x86-64.so.2 "$ROOT/lib64/"
# --force-depends: the dependencies are this machine's libraries, not
# installed in the empty root's database.
dpkg --root="$ROOT" --force-depends -i "$DEB" >"$WORK/dpkg-i.log" 2>&1 ||
  { cat "$WORK/dpkg-i.log"; fail "dpkg -i"; }
dpkg --root="$ROOT" -s kerf | grep -q '^Status: install ok installed' || fail "not installed"
export LD_LIBRARY_PATH="$ROOT/usr/lib/x86_64-linux-gnu"
export PYTHONPATH="$ROOT/usr/lib/python3/dist-packages"

step "the installed commands"
"$ROOT/usr/bin/kerf" --version | tee "$WORK/version"
grep -q "^kerf $VERSION$" "$WORK/version" || fail "kerf --version"
grep -q "libkerf_client.so.${VERSION%.*}" "$WORK/version" || fail "kerf --version names the library"
# From PATH, as a user types it.
[ "$(PATH="$ROOT/usr/bin:$PATH" command -v kerf)" = "$ROOT/usr/bin/kerf" ] || fail "kerf not on PATH"
PATH="$ROOT/usr/bin:$PATH" kerf --help | grep -q "^  track " || fail "kerf --help from PATH"
mkdir -p "$WORK/userstore"
"$ROOT/usr/bin/kerf" maps --store "$WORK/userstore" list >"$WORK/maps.txt" 2>&1 || { cat "$WORK/maps.txt"; fail "kerf maps list"; }
# A heavy command: kerf execs the installed kerf-engine (../libexec/kerf).
"$ROOT/usr/bin/kerf" track --help | grep -q -- "--calib" || fail "kerf track --help (kerf-engine)"
"$ROOT/usr/bin/kerfd" --help | grep -q -- "--config" || fail "kerfd --help"
"$ROOT/usr/bin/kerf-monitor" --help | grep -q -- "--tool" || fail "kerf-monitor --help"
ldd "$ROOT/usr/bin/kerfd" | grep -q "not found" && { ldd "$ROOT/usr/bin/kerfd"; fail "kerfd has unresolved libraries"; }

step "the installed systemd unit"
UNIT="$ROOT/usr/lib/systemd/system/kerfd.service"
# systemd's own check of the installed unit (keys, values, that ExecStart's
# binary is there and executable), with the root as the file system: the
# root gets this machine's standard units (sysinit.target, ...) beside the
# package's, which are not package files and do not disturb the removal.
if command -v systemd-analyze >/dev/null && [ -d /usr/lib/systemd/system ]; then
  cp -an /usr/lib/systemd/system/. "$ROOT/usr/lib/systemd/system/"
  systemd-analyze verify --man=no --root="$ROOT" kerfd.service >"$WORK/verify.log" 2>&1 ||
    { cat "$WORK/verify.log"; fail "systemd-analyze verify kerfd.service"; }
  [ ! -s "$WORK/verify.log" ] || { cat "$WORK/verify.log"; fail "systemd-analyze verify warns"; }
  echo "systemd-analyze verify: clean"
else
  echo "systemd-analyze not installed: unit not verified by systemd"
fi

step "kerfd from the installed unit's command line"
START=$(sed -n 's/^ExecStart=//p' "$UNIT")
PRE=$(sed -n 's/^ExecStartPre=//p' "$UNIT")
[ "$START" = "/usr/bin/kerfd --config /etc/kerf/kerfd.yaml" ] || fail "ExecStart is '$START'"
# The administrator's edit of the conffile: this test's DDS domain, the
# store systemd's StateDirectory would give, inside the root, a free port for
# the web view and its installed page files (kerfd at /usr/bin finds
# /usr/share/kerf/web by itself; in the root it is told).
CONFIG="$ROOT/etc/kerf/kerfd.yaml"
grep -qx "  listen: 127.0.0.1:8080" "$CONFIG" || fail "kerfd.yaml does not serve the web view on loopback"
sed -i "s|^  domain: 0|  domain: $DOMAIN|; s|^store: /var/lib/kerf/store|store: $ROOT/var/lib/kerf/store|
        s|^  listen: 127.0.0.1:8080|  listen: 127.0.0.1:0\\n  assets: $ROOT/usr/share/kerf/web|" "$CONFIG"
mkdir -p "$ROOT/var/lib/kerf/store"
/usr/bin/python3 -c "
import sys; sys.path.insert(0, '$SOURCE/tests/client')
import pathlib, with_kerfd; with_kerfd.write_store(pathlib.Path('$ROOT/var/lib/kerf/store'))"
ROOTED() { sed "s|/usr/bin/|$ROOT/usr/bin/|; s|/etc/kerf/|$ROOT/etc/kerf/|" <<<"$1"; }
$(ROOTED "$PRE") >"$WORK/check.log" 2>&1 || { cat "$WORK/check.log"; fail "ExecStartPre (--check-config)"; }
# Type=notify: kerfd must tell the service manager READY=1 (and STOPPING=1
# on SIGTERM) on $NOTIFY_SOCKET, or systemd would time the start out. A
# datagram socket stands in for systemd's.
/usr/bin/python3 - "$WORK/notify.sock" "$WORK/notify.txt" <<'PY' &
import socket, sys
s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
s.bind(sys.argv[1])
s.settimeout(180)
with open(sys.argv[2], "w") as out:
    while True:
        try:
            message = s.recv(4096).decode()
        except socket.timeout:
            break
        out.write(message + "\n")
        out.flush()
        if "STOPPING=1" in message:
            break
PY
NOTIFY_PID=$!
for _ in $(seq 100); do [ -S "$WORK/notify.sock" ] && break; sleep 0.1; done
NOTIFY_SOCKET="$WORK/notify.sock" $(ROOTED "$START") >"$WORK/kerfd.log" 2>&1 &
KERFD_PID=$!
/usr/bin/python3 - "$DOMAIN" <<'PY' || { cat "$WORK/kerfd.log"; fail "no poses from the installed kerfd"; }
import sys, time
import kerf
print("python module", kerf.__file__)
with kerf.Client(domain_id=int(sys.argv[1])) as c:
    assert c.wait_for_server(30.0), "no server"
    deadline = time.time() + 20
    while time.time() < deadline:
        p = c.latest("demo")
        if p is not None and p.ok:
            break
        time.sleep(0.05)
    print(p)
    assert p is not None and p.ok and p.beam_id == "beam-7", p
    mesh = c.get_mesh("beam-7", timeout=10)
    assert mesh.vertices.shape == (8, 3), mesh
    print("poses and the beam-7 mesh from the installed kerfd")
PY
URL=$(sed -n 's/.*serving the workshop screen on \([^ ]*\).*/\1/p' "$WORK/kerfd.log" | head -1)
[ -n "$URL" ] || { cat "$WORK/kerfd.log"; fail "the installed kerfd does not serve the web view"; }
/usr/bin/python3 - "$URL" <<'PY' || fail "the web view's page or three.js (libjs-three) from the installed kerfd"
import sys, urllib.request
base = sys.argv[1].rstrip("/")
for path, needle in (("/", b"<html"), ("/app.js", b""), ("/three/three.min.js", b"THREE")):
    with urllib.request.urlopen(base + path, timeout=10) as r:
        body = r.read()
        assert r.status == 200 and needle in body, (path, r.status, body[:80])
print("web view from the installed kerfd at", base)
PY
kill -TERM "$KERFD_PID"; wait "$KERFD_PID" || fail "kerfd did not exit 0 on SIGTERM"
KERFD_PID=
wait "$NOTIFY_PID" || true
NOTIFY_PID=
grep -q "^READY=1" "$WORK/notify.txt" || { cat "$WORK/notify.txt"; fail "kerfd never sent READY=1 (Type=notify)"; }
grep -q "^STOPPING=1" "$WORK/notify.txt" || { cat "$WORK/notify.txt"; fail "kerfd never sent STOPPING=1"; }
echo "sd_notify: $(tr '\n' ' ' <"$WORK/notify.txt")"

step "remove and purge: the store stays"
dpkg --root="$ROOT" -r kerf >"$WORK/dpkg-r.log" 2>&1 || { cat "$WORK/dpkg-r.log"; fail "dpkg -r"; }
[ ! -e "$ROOT/usr/bin/kerf" ] || fail "kerf still there after removal"
[ -f "$ROOT/var/lib/kerf/store/beam-7.ply" ] || fail "removal touched the store"
[ -f "$ROOT/etc/kerf/kerfd.yaml" ] || fail "removal (not purge) deleted the edited conffile"
dpkg --root="$ROOT" --purge kerf >"$WORK/dpkg-p.log" 2>&1 || { cat "$WORK/dpkg-p.log"; fail "dpkg --purge"; }
[ -f "$ROOT/var/lib/kerf/store/beam-7.ply" ] || fail "purge touched the store"
echo "deb test: OK ($(basename "$DEB"), $(du -h "$DEB" | cut -f1))"
