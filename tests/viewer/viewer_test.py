"""The browser viewer (server/viewer.h) in a real browser.

A trajopt-server from $TRAJOPT_BIN_DIR serves /viewer/ on loopback; headless
Chromium (Debian's `chromium`), driven through its DevTools protocol over a
websocket (python3-websocket), loads the page, the `trajopt` CLI plans the
demo problem through the server (and writes `--html`), and the tests check
the DOM, that the canvas changes while the trajectory plays (the pixels of
two screenshots differ) and that the console stays free of errors. The
screenshots are kept in $TRAJOPT_VIEWER_ARTEFACTS (the build's viewer/).
Without chromium the browser tests skip; the HTTP ones (tenants, assets)
run anyway.

Run by ctest as: /usr/bin/python3 -m pytest tests/viewer
"""

from __future__ import annotations

import base64
import hashlib
import http.client
import json
import os
import shutil
import signal
import socket
import struct
import subprocess
import tempfile
import time
import zlib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

SOURCE_DIR = Path(__file__).resolve().parents[2]
DEMO = SOURCE_DIR / "models" / "demo_arm"
BIN_DIR = Path(os.environ.get("TRAJOPT_BIN_DIR", SOURCE_DIR / "build" / "bin"))
ARTEFACTS = Path(os.environ.get("TRAJOPT_VIEWER_ARTEFACTS", BIN_DIR.parent / "viewer"))
CHROMIUM = shutil.which("chromium")
# WebGL without a GPU: ANGLE on SwiftShader, which Chromium gates behind
# --enable-unsafe-swiftshader since it runs shaders on the CPU.
CHROMIUM_FLAGS = ["--headless=new", "--no-sandbox", "--disable-dev-shm-usage",
                  "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                  "--ignore-gpu-blocklist", "--no-first-run", "--no-default-browser-check",
                  "--disable-extensions", "--disable-background-networking",
                  "--disable-breakpad", "--disable-crash-reporter",
                  "--window-size=1100,900", "--remote-debugging-port=0"]

needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="chromium is not installed (apt-get install chromium)")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(check: Callable[[], Any], what: str, timeout_s: float = 20.0) -> Any:
    deadline = time.monotonic() + timeout_s
    while True:
        value = check()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.05)


class Server:
    """A trajopt-server on loopback with the demo arm (its default --model-dir)."""

    def __init__(self, *flags: str, metrics_host: str = "127.0.0.1") -> None:
        self.grpc = f"127.0.0.1:{free_port()}"
        self.http_port = free_port()
        self.log = tempfile.TemporaryFile()
        self.process = subprocess.Popen(
            [str(BIN_DIR / "trajopt-server"), f"--listen={self.grpc}",
             f"--metrics-listen={metrics_host}:{self.http_port}", "--workers=1", *flags],
            stdout=self.log, stderr=subprocess.STDOUT)
        try:
            wait_for(self._up, "trajopt-server's HTTP port", 60)
        except BaseException:
            self.stop()
            raise

    def _up(self) -> bool:
        if self.process.poll() is not None:
            self.log.seek(0)
            raise AssertionError(f"trajopt-server exited:\n{self.log.read().decode()}")
        try:
            return self.get("/metrics")[0] == 200
        except OSError:
            return False

    def get(self, path: str, token: str | None = None) -> tuple[int, bytes]:
        connection = http.client.HTTPConnection("127.0.0.1", self.http_port, timeout=10)
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        connection.request("GET", path, headers=headers)
        response = connection.getresponse()
        body = response.read()
        connection.close()
        return response.status, body

    def get_json(self, path: str, token: str | None = None) -> tuple[int, Any]:
        status, body = self.get(path, token)
        return status, json.loads(body)

    def url(self, path: str) -> str:
        return f"http://127.0.0.1:{self.http_port}{path}"

    def stop(self) -> None:
        self.process.send_signal(signal.SIGTERM)
        try:
            self.process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        self.log.close()


def plan_demo(server: Server, *extra: str, token: str | None = None) -> dict:
    """Plans models/demo_arm's problem through `server` with the CLI."""
    command = [str(BIN_DIR / "trajopt"), "--server", server.grpc]
    if token:
        command += ["--token", token]
    command += ["plan", "--robot", str(DEMO / "demo_arm.urdf"), "--srdf",
                str(DEMO / "demo_arm.srdf"), "--scene", str(DEMO / "scene.yaml"),
                "--request", str(DEMO / "request.yaml"), "--json", *extra]
    done = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


# ---------------------------------------------------------------- browser

class Browser:
    """Headless Chromium and one page of it, over the DevTools protocol."""

    def __init__(self) -> None:
        import websocket  # python3-websocket

        self.profile = tempfile.mkdtemp(prefix="trajopt-chromium-")
        # A session of its own: close() ends chromium and every helper
        # process it started, and nothing else.
        self.process = subprocess.Popen(
            [CHROMIUM, *CHROMIUM_FLAGS, f"--user-data-dir={self.profile}", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        self.ws = None
        try:
            port_file = Path(self.profile, "DevToolsActivePort")
            lines = wait_for(lambda: port_file.exists() and port_file.read_text().split(),
                             "chromium's DevToolsActivePort", 60)
            connection = http.client.HTTPConnection("127.0.0.1", int(lines[0]), timeout=10)
            connection.request("GET", "/json/list")
            pages = [t for t in json.loads(connection.getresponse().read())
                     if t["type"] == "page"]
            connection.close()
            self.ws = websocket.create_connection(pages[0]["webSocketDebuggerUrl"], timeout=60,
                                                  suppress_origin=True)
            self.next_id = 0
            self.errors: list[str] = []
            for domain in ("Page", "Runtime", "Log"):
                self.call(f"{domain}.enable")
        except BaseException:
            self.close()
            raise

    def _note(self, message: dict) -> None:
        method, params = message.get("method"), message.get("params", {})
        if method == "Runtime.consoleAPICalled" and params["type"] in ("error", "assert"):
            self.errors.append("console: " + " ".join(
                str(a.get("value", a.get("description"))) for a in params["args"]))
        elif method == "Runtime.exceptionThrown":
            details = params["exceptionDetails"]
            self.errors.append("exception: " + details.get("exception", {}).get(
                "description", details.get("text", "")))
        elif method == "Log.entryAdded" and params["entry"]["level"] == "error":
            self.errors.append(f"log: {params['entry']['text']} {params['entry'].get('url', '')}")

    def call(self, method: str, **params: Any) -> dict:
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            message = json.loads(self.ws.recv())
            if message.get("id") == self.next_id:
                if "error" in message:
                    raise AssertionError(f"{method}: {message['error']}")
                return message["result"]
            self._note(message)

    def evaluate(self, expression: str) -> Any:
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True,
                           awaitPromise=True)
        if "exceptionDetails" in result:
            raise AssertionError(f"{expression}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def open(self, url: str) -> None:
        self.errors.clear()
        self.call("Page.navigate", url=url)
        wait_for(lambda: self.evaluate("document.readyState") == "complete", f"{url} to load")

    def screenshot(self, selector: str | None = None) -> bytes:
        params: dict[str, Any] = {"format": "png"}
        if selector:
            box = self.evaluate(
                f"(() => {{ const r = document.querySelector('{selector}')"
                ".getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; })()")
            params["clip"] = {"x": box[0], "y": box[1], "width": box[2], "height": box[3],
                              "scale": 1}
        return base64.b64decode(self.call("Page.captureScreenshot", **params)["data"])

    def close(self) -> None:
        if self.ws is not None:
            self.ws.close()
        try:
            os.killpg(self.process.pid, signal.SIGTERM)
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait()
        except ProcessLookupError:
            pass
        shutil.rmtree(self.profile, ignore_errors=True)


def png_pixels(png: bytes) -> tuple[int, int, list[bytes]]:
    """The rows of an 8-bit RGB or RGBA PNG (what Chromium writes), unfiltered."""
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    at, idat, width, height, channels = 8, b"", 0, 0, 0
    while at < len(png):
        length, kind = struct.unpack(">I4s", png[at:at + 8])
        data = png[at + 8:at + 8 + length]
        if kind == b"IHDR":
            width, height, depth, color = struct.unpack(">IIBB", data[:10])
            assert depth == 8 and color in (2, 6), (depth, color)
            channels = 3 if color == 2 else 4
        elif kind == b"IDAT":
            idat += data
        at += 12 + length
    raw = zlib.decompress(idat)
    stride = width * channels
    rows: list[bytes] = []
    previous = bytearray(stride)
    for y in range(height):
        kind, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for x in range(stride):
            a = line[x - channels] if x >= channels else 0
            b = previous[x]
            c = previous[x - channels] if x >= channels else 0
            if kind == 1:
                line[x] = (line[x] + a) & 0xFF
            elif kind == 2:
                line[x] = (line[x] + b) & 0xFF
            elif kind == 3:
                line[x] = (line[x] + (a + b) // 2) & 0xFF
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 0xFF
        rows.append(bytes(line))
        previous = line
    return width, channels, rows


def changed_pixels(first: bytes, second: bytes) -> int:
    width, channels, rows_a = png_pixels(first)
    _, _, rows_b = png_pixels(second)
    assert len(rows_a) == len(rows_b)
    return sum(row_a[x * channels:(x + 1) * channels] != row_b[x * channels:(x + 1) * channels]
               for row_a, row_b in zip(rows_a, rows_b) for x in range(width))


def non_background_pixels(png: bytes) -> int:
    """Pixels that are neither the clear colour (0xf7f8fa) nor grid grey."""
    width, channels, rows = png_pixels(png)
    count = 0
    for row in rows:
        for x in range(width):
            r, g, b = row[x * channels:x * channels + 3]
            if abs(r - g) > 40 or abs(g - b) > 40:  # the robot's orange, the scene's blue
                count += 1
    return count


def check_playing_canvas_changes(browser: Browser, name: str) -> None:
    """The canvas at t = 0 and where playing took it (paused there, since a
    screenshot of software WebGL takes longer than the motion) differ."""
    def shown_time() -> float:
        return float(browser.evaluate("document.getElementById('time').textContent").split()[2])

    browser.evaluate("(() => { const s = document.getElementById('scrubber'); s.value = 0;"
                     " s.dispatchEvent(new Event('input')); })()")
    assert browser.evaluate("document.getElementById('play').textContent") == "Play"
    assert shown_time() == 0
    first = browser.screenshot("#canvas")
    duration = float(browser.evaluate(
        "document.getElementById('time').textContent").split()[5])
    browser.evaluate("document.getElementById('play').click()")
    # Playing moves the clock by itself; pause it mid-motion.
    wait_for(lambda: shown_time() > 0.3 * duration, "the motion to play")
    browser.evaluate("document.getElementById('play').click()")
    played = shown_time()
    assert 0 < played <= duration + 0.5
    second = browser.screenshot("#canvas")
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    (ARTEFACTS / f"{name}.png").write_bytes(browser.screenshot())
    (ARTEFACTS / f"{name}_canvas_t0.png").write_bytes(first)
    assert non_background_pixels(first) > 2000, "the robot and the scene are not drawn"
    changed = changed_pixels(first, second)
    assert changed > 500, f"only {changed} pixels changed between t = 0 s and t = {played} s"


@pytest.fixture(scope="module")
def server() -> Iterator[Server]:
    s = Server()
    yield s
    s.stop()


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    if CHROMIUM is None:
        pytest.skip("chromium is not installed (apt-get install chromium)")
    b = Browser()
    yield b
    b.close()


@needs_chromium
def test_page_lists_a_plan_follows_its_iterations_and_plays_it(
        server: Server, browser: Browser, tmp_path: Path) -> None:
    browser.open(server.url("/viewer/"))
    wait_for(lambda: browser.evaluate("document.querySelectorAll('#robots li').length") >= 1,
             "the demo robot in the robot list")
    result = plan_demo(server, "--html", str(tmp_path / "plan.html"))
    assert result["success"]
    # The list polls every 2 s; the plan shows up with its state.
    state = wait_for(lambda: browser.evaluate(
        "(() => { const s = document.querySelector('#plans li .state');"
        " return s && s.textContent; })()"), "the plan in the plan list")
    assert state == "succeeded"
    browser.evaluate("document.querySelector('#plans li button').click()")
    iterations = wait_for(lambda: int(browser.evaluate(
        "document.getElementById('iteration-count').textContent")), "the plan's iterations")
    assert iterations >= result["iterations"] >= 1
    summary = json.loads(wait_for(lambda: browser.evaluate(
        "document.getElementById('summary').textContent"), "the plan's summary"))
    assert summary["state"] == "succeeded"
    assert summary["result"]["termination"] == result["termination"]
    assert abs(summary["result"]["duration_s"] - result["duration_s"]) < 1e-9
    assert browser.evaluate("document.getElementById('play').disabled") is False
    assert browser.evaluate("location.hash").startswith("#plan=")
    check_playing_canvas_changes(browser, "demo_plan")
    assert browser.errors == []


@needs_chromium
def test_html_export_opens_from_a_file_and_plays(server: Server, browser: Browser,
                                                 tmp_path: Path) -> None:
    page = tmp_path / "plan.html"
    result = plan_demo(server, "--html", str(page))
    html = page.read_text()
    assert "<script src=" not in html and '<link rel="stylesheet"' not in html
    browser.open(page.as_uri())
    wait_for(lambda: browser.evaluate("document.getElementById('play').disabled") is False,
             "the standalone page's motion")
    summary = json.loads(browser.evaluate("document.getElementById('summary').textContent"))
    assert summary["result"]["iterations"] == result["iterations"]
    # Nothing was fetched: no resource but the file itself.
    assert browser.evaluate("performance.getEntriesByType('resource').length") == 0
    assert browser.evaluate("document.getElementById('sidebar').hidden") is True
    check_playing_canvas_changes(browser, "standalone_plan")
    assert browser.errors == []


def test_events_stream_every_iteration_then_the_result(server: Server) -> None:
    result = plan_demo(server)
    status, plans = server.get_json("/viewer/api/plans")
    assert status == 200 and plans[0]["state"] == "succeeded"
    status, body = server.get("/viewer/api/plan/events?id=" + plans[0]["request_id"])
    assert status == 200
    events = [block for block in body.decode().split("\n\n") if block.startswith("event:")]
    progress = [e for e in events if e.startswith("event: progress")]
    assert len(progress) >= result["iterations"]
    assert events[-1].startswith("event: done")
    done = json.loads(events[-1].split("data: ", 1)[1])
    assert done["result"]["success"] is True


def test_plan_document_poses_every_drawn_link_at_every_point(server: Server) -> None:
    result = plan_demo(server)
    _, plans = server.get_json("/viewer/api/plans")
    status, doc = server.get_json("/viewer/api/plan?id=" + plans[0]["request_id"])
    assert status == 200
    links = doc["robot"]["links"]
    assert len(links) >= 7 and all(link["geometry"] for link in links)
    assert len(doc["motion"]["times"]) == len(result["time_from_start_s"])
    assert doc["motion"]["times"] == pytest.approx(result["time_from_start_s"])
    assert all(len(pose) == 7 * len(links) for pose in doc["motion"]["poses"])
    assert {o["id"] for o in doc["scene"]["objects"]} >= {"table"}


def test_only_the_compiled_in_assets_are_served(server: Server) -> None:
    status, page = server.get("/viewer/")
    assert status == 200 and b'<script src="viewer.js"></script>' in page
    for name in ("three.min.js", "OrbitControls.js", "viewer.js", "viewer.css"):
        assert server.get("/viewer/" + name)[0] == 200, name
    for path in ("/viewer/../../etc/passwd", "/viewer/%2e%2e/server.cc", "/viewer/viewer.h",
                 "/viewer/CMakeLists.txt", "/viewer/three.js"):
        assert server.get(path)[0] == 404, path
    status, error = server.get_json("/viewer/api/plan?id=nope")
    assert status == 404 and error["reason"] == "UNKNOWN_PLAN"
    status, error = server.get_json("/viewer/api/plan")
    assert status == 400 and error["reason"] == "MISSING_ID"


def write_tokens(folder: Path) -> dict[str, str]:
    tokens = {"alice": "alice-token-0123456789", "bob": "bob-token-0123456789"}
    (folder / "tokens").write_text("".join(
        f"{tenant} {hashlib.sha256(token.encode()).hexdigest()}\n"
        for tenant, token in tokens.items()))
    return tokens


def test_with_tokens_each_tenant_sees_only_its_own_plans(tmp_path: Path) -> None:
    tokens = write_tokens(tmp_path)
    server = Server(f"--tokens={tmp_path / 'tokens'}")
    try:
        status, error = server.get_json("/viewer/api/plans")
        assert status == 401 and error["reason"] == "MISSING_TOKEN"
        status, error = server.get_json("/viewer/api/robots", token="guess")
        assert status == 401 and error["reason"] == "UNKNOWN_TOKEN"
        assert server.get_json("/viewer/api/info")[0] == 401
        plan_demo(server, token=tokens["alice"])
        _, alice = server.get_json("/viewer/api/plans", token=tokens["alice"])
        _, bob = server.get_json("/viewer/api/plans", token=tokens["bob"])
        assert len(alice) == 1 and bob == []
        request_id = alice[0]["request_id"]
        status, error = server.get_json("/viewer/api/plan?id=" + request_id, token=tokens["bob"])
        assert status == 404 and error["reason"] == "UNKNOWN_PLAN"
        assert server.get(f"/viewer/api/plan/events?id={request_id}",
                          token=tokens["bob"])[0] == 404
        subprocess.run([str(BIN_DIR / "trajopt"), "--server", server.grpc, "--token",
                        tokens["alice"], "scenes", "push", str(DEMO / "scene.yaml")],
                       check=True, stdout=subprocess.DEVNULL, timeout=60)
        _, scenes = server.get_json("/viewer/api/scenes", token=tokens["alice"])
        assert len(scenes) == 1
        assert server.get_json("/viewer/api/scenes", token=tokens["bob"])[1] == []
        status, error = server.get_json("/viewer/api/scene?id=" + scenes[0]["scene_id"],
                                        token=tokens["bob"])
        assert status == 404 and error["reason"] == "UNKNOWN_SCENE"
        # The page itself holds no data; it asks for the token.
        assert server.get("/viewer/")[0] == 200
    finally:
        server.stop()


def test_with_tokens_a_non_loopback_http_port_serves_no_viewer(tmp_path: Path) -> None:
    write_tokens(tmp_path)
    server = Server(f"--tokens={tmp_path / 'tokens'}", metrics_host="0.0.0.0")
    try:
        assert server.get("/metrics")[0] == 200
        assert server.get("/viewer/")[0] == 404
        assert server.get("/viewer/api/plans")[0] == 404
    finally:
        server.stop()
