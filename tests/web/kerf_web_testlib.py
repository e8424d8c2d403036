"""Helpers for the web view's tests and benchmark: the synthetic workshop,
a kerfd serving it (DDS and the web view on loopback), headless Chromium.

Paths come from the environment ctest sets (KERF_BUILD_DIR, KERF_SOURCE_DIR);
everything is written below a temporary folder (or KERF_WEB_OUT)."""
import json
import os
import re
import signal
import subprocess
import tempfile
import time

BUILD = os.environ.get("KERF_BUILD_DIR", os.path.join(os.path.dirname(__file__), "../../build/release"))
SOURCE = os.environ.get("KERF_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "../.."))
KERFD = os.path.join(BUILD, "server/service/kerfd/kerfd")
KERF = os.path.join(BUILD, "tools/kerf/kerf")
FIXTURE = os.path.join(BUILD, "tests/web/kerf-web-fixture")
LOOPBACK_XML = os.path.join(SOURCE, "deploy/cyclonedds-loopback.xml")

CHROME_FLAGS = [
    "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-default-apps", "--disable-extensions", "--mute-audio",
    # WebGL without a GPU: SwiftShader, which Chromium now wants asked for.
    "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
    # Background tabs and hidden windows must not be throttled in a test.
    "--disable-background-timer-throttling", "--disable-renderer-backgrounding",
    "--disable-backgrounding-occluded-windows",
]


def dds_env():
    env = dict(os.environ)
    env["CYCLONEDDS_URI"] = "file://" + os.path.abspath(LOOPBACK_XML)
    return env


def render_workshop(out, frames=30):
    """The jointed beam's drill and saw clips and a store with its ground truth map."""
    marker = os.path.join(out, "fixture.json")
    if os.path.exists(marker):
        return json.load(open(marker))
    os.makedirs(out, exist_ok=True)
    r = subprocess.run([FIXTURE, "render", out, "--frames", str(frames)], capture_output=True,
                       text=True, timeout=600)
    if r.returncode != 0:
        raise RuntimeError("kerf-web-fixture render failed: " + r.stderr)
    info = json.loads(r.stdout.strip().splitlines()[-1])
    json.dump(info, open(marker, "w"))
    return info


def image_tool(tool, out, fps=30, beam="demo-beam"):
    return (f"  - {{tool_id: {tool}, source: '{out}/{tool}/frames', fps: {fps}, "
            f"calibration: '{out}/{tool}/calib.yml', family: stag-hd11, tag_size: 0.020, "
            f"preload: true, beam: {beam}}}\n")


def orbit_tool(tool, fps=30, radius=0.5):
    return f"  - {{tool_id: {tool}, source: 'orbit:{radius}', fps: {fps}, beam: auto, markers: [1]}}\n"


class Kerfd:
    """kerfd with the web view on 127.0.0.1 (a free port), killed on exit."""

    # The tools' threads at nice 0, as the page's: kerfd's default (nice -5,
    # granted to root) puts them ahead of everything else on purpose
    # (docs/protocol.md, "Under load"), so on a machine whose cores are
    # already saturated a browser on the same machine gets a few poses a
    # second. These tests check what the page shows, not that trade-off.
    SCHEDULING = "scheduling: {tool_nice: 0}\n"

    def __init__(self, workdir, domain, tools_yaml, store="", web_extra="", status_period=0.5):
        self.workdir = workdir
        self.domain = domain
        os.makedirs(workdir, exist_ok=True)
        self.config = os.path.join(workdir, "kerfd.yaml")
        self.log_path = os.path.join(workdir, "kerfd.log")
        web = "web: {listen: '127.0.0.1:0'" + (", " + web_extra if web_extra else "") + "}\n"
        with open(self.config, "w") as f:
            f.write(f"server_id: kerfd-web-test\nlog_level: info\nstatus_period_s: {status_period}\n"
                    f"dds: {{domain: {domain}, config: '{os.path.abspath(LOOPBACK_XML)}'}}\n"
                    f"ros2: false\n" + self.SCHEDULING + (f"store: '{store}'\n" if store else "") + web +
                    "tools:\n" + tools_yaml)
        self.proc = None
        self.url = None

    def __enter__(self):
        self.log = open(self.log_path, "w")
        self.proc = subprocess.Popen([KERFD, "--config", self.config], stdout=self.log,
                                     stderr=subprocess.STDOUT, env=dds_env())
        deadline = time.time() + 120
        while time.time() < deadline:
            text = open(self.log_path).read()
            m = re.search(r"serving the workshop screen on (\S+)", text)
            if m and re.search(r"serving \d+ tools", text):
                self.url = m.group(1)
                return self
            if self.proc.poll() is not None:
                raise RuntimeError(f"kerfd exited ({self.proc.returncode}): {text}")
            time.sleep(0.1)
        raise RuntimeError("kerfd did not start serving: " + open(self.log_path).read())

    def alive(self):
        return self.proc is not None and self.proc.poll() is None

    def stop(self, timeout=20):
        if not self.alive():
            return self.proc.returncode if self.proc else None
        self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            return None

    def __exit__(self, *exc):
        self.stop()
        self.log.close()

    def log_text(self):
        return open(self.log_path).read()

    def cpu_seconds(self):
        """kerfd's user + system CPU time so far."""
        with open(f"/proc/{self.proc.pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def port_of(url):
    return int(re.search(r":(\d+)/", url).group(1))


def watch(domain, tool, duration, count=0):
    """`kerf watch` (the DDS reference) in the background: call .result() for its poses."""
    args = [KERF, "watch", "--domain", str(domain), "--tool", tool, "--duration", str(duration),
            "--wait", "20"]
    if count:
        args += ["--count", str(count)]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dds_env())

    class Result:
        def result(self, timeout=120):
            out, err = proc.communicate(timeout=timeout)
            if proc.returncode != 0:
                raise RuntimeError("kerf watch failed: " + err)
            poses = []
            for line in out.splitlines():
                if line.startswith("#") or not line.strip():
                    continue
                f = line.split()
                poses.append({"tool_id": f[0], "beam_id": f[1], "map_version": int(f[2]),
                              "frame_seq": int(f[3]), "state": f[4].lower(),
                              "exposure_time": float(f[5]),
                              "position": [float(x) for x in f[6:9]],
                              "orientation": [float(x) for x in f[9:13]],
                              "markers": int(f[13])})
            return poses
    return Result()


def kerf_request(domain, *args):
    r = subprocess.run([KERF, "request", *args, "--domain", str(domain), "--wait", "15"],
                       capture_output=True, text=True, timeout=60, env=dds_env())
    return r.returncode, r.stdout + r.stderr


def dds_mesh(domain, beam, out_json=None):
    args = [FIXTURE, "dds-mesh", "--domain", str(domain), "--beam", beam]
    if out_json:
        args += ["--out", out_json]
    r = subprocess.run(args, capture_output=True, text=True, timeout=60, env=dds_env())
    if r.returncode != 0:
        raise RuntimeError("dds-mesh: " + r.stderr)
    return json.loads(r.stdout.strip().splitlines()[-1])


def chrome(width=1280, height=800, mobile=False):
    """Headless Chromium through Debian's chromedriver."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    options = webdriver.ChromeOptions()
    options.binary_location = "/usr/bin/chromium"
    for flag in CHROME_FLAGS + [f"--window-size={width},{height}"]:
        options.add_argument(flag)
    options.add_argument("--user-data-dir=" + tempfile.mkdtemp(prefix="kerf-chrome-"))
    if mobile:
        options.add_experimental_option("mobileEmulation", {
            "deviceMetrics": {"width": width, "height": height, "pixelRatio": 2.0}})
    driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)
    driver.set_page_load_timeout(60)
    driver.set_script_timeout(60)
    return driver


def wait_for(driver, script, timeout=30, interval=0.2):
    """Polls a JavaScript expression until it is truthy; returns its value."""
    deadline = time.time() + timeout
    value = None
    while time.time() < deadline:
        value = driver.execute_script("try { return " + script + "; } catch (e) { return null; }")
        if value:
            return value
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout} s waiting for: {script} (last {value!r})")
