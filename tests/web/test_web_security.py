"""Access to the workshop screen: with a token file every HTTP request and
the WebSocket need the token (header, cookie or ?token=), a client without
it gets nothing; without one, only loopback names and same-origin pages;
TLS with a certificate and key; a non-loopback address without a token is
refused at configuration time."""
import http.client
import os
import ssl
import subprocess
import tempfile
import time

import pytest
import websocket

import kerf_web_testlib as lib

DOMAIN = 95
OUT = tempfile.mkdtemp(prefix="kerf-web-security-")
TOKEN = "kerf-test-token-0123456789abcdef"


def get(port, path, headers=None, tls=None):
    if tls:
        conn = http.client.HTTPSConnection("127.0.0.1", port, timeout=10, context=tls)
    else:
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    conn.request("GET", path, headers=headers or {})
    r = conn.getresponse()
    body = r.read()
    conn.close()
    return r.status, dict(r.getheaders()), body


def hello(url, **kwargs):
    ws = websocket.create_connection(url, timeout=10, **kwargs)
    m = ws.recv()
    ws.close()
    return m


@pytest.fixture(scope="module")
def token_file():
    path = os.path.join(OUT, "token")
    with open(path, "w") as f:
        f.write(TOKEN + "\n")
    return path


def test_token_guards_every_request_and_the_socket(token_file):
    tools = lib.orbit_tool("drill")
    with lib.Kerfd(os.path.join(OUT, "token-kerfd"), DOMAIN, tools,
                   web_extra=f"token_file: '{token_file}'") as k:
        port = lib.port_of(k.url)
        for path in ("/", "/3d", "/status", "/ar/drill", "/app.js", "/three/three.min.js",
                     "/kerf-client.js", "/ws", "/nonexistent"):
            status, _, body = get(port, path)
            assert status == 401 and body == b"", (path, status, body[:80])
        status, _, _ = get(port, "/?token=wrong-token-0123456789")
        assert status == 401
        status, headers, body = get(port, "/?token=" + TOKEN)
        assert status == 200 and b"Kerf" in body
        cookie = headers.get("Set-Cookie", "")
        assert cookie.startswith("kerf_token=" + TOKEN) and "HttpOnly" in cookie
        assert get(port, "/three/three.min.js", {"Cookie": "kerf_token=" + TOKEN})[0] == 200
        assert get(port, "/app.js", {"Authorization": "Bearer " + TOKEN})[0] == 200
        ws = k.url.replace("http://", "ws://") + "ws"
        with pytest.raises(Exception):
            hello(ws)
        with pytest.raises(Exception):
            hello(ws, header=["Authorization: Bearer not-the-token-0123456"])
        assert '"hello"' in hello(ws, header=["Authorization: Bearer " + TOKEN])
        assert '"hello"' in hello(ws, cookie="kerf_token=" + TOKEN)
        assert '"hello"' in hello(ws + "?token=" + TOKEN)

        # A real browser: without the token, an empty 401; with it, the page works.
        d = lib.chrome(800, 600)
        try:
            d.get(k.url + "3d")
            assert "Kerf" not in d.page_source
            d.get(k.url + "status?token=" + TOKEN)
            lib.wait_for(d, "kerf.stats.status && kerf.stats.poses['drill'] > 3", timeout=60)
        finally:
            d.quit()


def test_loopback_without_token_checks_host_and_origin():
    with lib.Kerfd(os.path.join(OUT, "open"), DOMAIN, lib.orbit_tool("drill")) as k:
        port = lib.port_of(k.url)
        assert get(port, "/")[0] == 200
        assert get(port, "/", {"Host": f"localhost:{port}"})[0] == 200
        # DNS rebinding: a name that resolved to 127.0.0.1 for someone's page.
        assert get(port, "/", {"Host": f"attacker.example:{port}"})[0] == 401
        ws = k.url.replace("http://", "ws://") + "ws"
        assert '"hello"' in hello(ws, origin=f"http://127.0.0.1:{port}")
        with pytest.raises(Exception):
            hello(ws, origin="http://attacker.example")
        with pytest.raises(Exception):
            hello(ws, origin="http://127.0.0.1:1")  # another local site


def make_certificate():
    cert, key = os.path.join(OUT, "cert.pem"), os.path.join(OUT, "key.pem")
    subprocess.run(["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256",
                    "-nodes", "-keyout", key, "-out", cert, "-days", "2", "-subj", "/CN=kerf-test",
                    "-addext", "subjectAltName=IP:127.0.0.1"], check=True, capture_output=True)
    return cert, key


def test_tls(token_file):
    cert, key = make_certificate()
    extra = f"token_file: '{token_file}', tls: {{certificate: '{cert}', key: '{key}'}}"
    with lib.Kerfd(os.path.join(OUT, "tls"), DOMAIN, lib.orbit_tool("drill"), web_extra=extra) as k:
        assert k.url.startswith("https://")
        port = lib.port_of(k.url)
        ctx = ssl.create_default_context(cafile=cert)
        status, headers, body = get(port, "/?token=" + TOKEN, tls=ctx)
        assert status == 200 and b"Kerf" in body
        assert "Secure" in headers.get("Set-Cookie", "")
        assert get(port, "/", tls=ctx)[0] == 401
        with pytest.raises(Exception):
            get(port, "/?token=" + TOKEN)  # plain HTTP to the TLS port
        wss = k.url.replace("https://", "wss://") + "ws"
        assert '"hello"' in hello(wss, header=["Authorization: Bearer " + TOKEN],
                                  sslopt={"ca_certs": cert})
        # Poses over wss, acked as a browser does.
        ws = websocket.create_connection(wss, timeout=10, header=["Authorization: Bearer " + TOKEN],
                                         sslopt={"ca_certs": cert})
        n = poses = 0
        deadline = time.time() + 10
        while poses < 10 and time.time() < deadline:
            m = ws.recv()
            n += 1
            poses += '"type":"pose"' in m
            ws.send('{"type":"ack","count":%d}' % n)
        ws.close()
        assert poses >= 10
    # A key that is not the certificate's: refused at start, saying so.
    other = os.path.join(OUT, "other.pem")
    subprocess.run(["openssl", "genpkey", "-algorithm", "EC", "-pkeyopt", "ec_paramgen_curve:P-256",
                    "-out", other], check=True, capture_output=True)
    bad = lib.Kerfd(os.path.join(OUT, "tls-bad"), DOMAIN, lib.orbit_tool("drill"),
                    web_extra=f"token_file: '{token_file}', tls: {{certificate: '{cert}', key: '{other}'}}")
    with pytest.raises(RuntimeError) as e:
        bad.__enter__()
    assert "web.tls" in str(e.value)


def test_config_refuses_an_open_network_address():
    path = os.path.join(OUT, "lan.yaml")
    with open(path, "w") as f:
        f.write("web: {listen: '0.0.0.0:8080'}\ntools:\n" + lib.orbit_tool("drill"))
    r = subprocess.run([lib.KERFD, "--config", path, "--check-config"], capture_output=True, text=True,
                       timeout=30)
    assert r.returncode == 2
    assert "web.token_file: required" in r.stderr + r.stdout
