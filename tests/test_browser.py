"""Meshcat pages in a real browser: Debian's headless chromium with SwiftShader WebGL.

- A `drake-pinch run --html` recording, opened from file:// after its Meshcat server is gone, with
  chromium's own --screenshot (and --virtual-time-budget to let the page and its animation run).
- The live page of a running view, driven over the Chrome DevTools Protocol on a pipe
  (--remote-debugging-pipe): --dump-dom and --virtual-time-budget cannot be used there, since
  virtual time never runs out while the page's websocket to Meshcat is open. The test reads the
  controls from the DOM, takes a screenshot, moves the γ_s slider and clicks Reset and Stop.

chromium is required (CI installs it: apt-get install -y chromium); without it these tests fail.
"""

import base64
import json
import os
import re
import select
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from drake_pinch.scenario import load_scenario
from drake_pinch.view import FD_SLIDER, GAMMA_SLIDER, RESET_BUTTON, STOP_BUTTON, run_view
from drake_pinch.visualize import start_meshcat

CHROMIUM = os.environ.get("DRAKE_PINCH_CHROMIUM", "/usr/bin/chromium")
# WebGL without a GPU: ANGLE on SwiftShader. This machine has no internet: no background
# requests, no component updates, no first-run work; a fresh profile for every run.
FLAGS = ["--headless", "--no-sandbox", "--enable-unsafe-swiftshader", "--use-gl=angle",
         "--use-angle=swiftshader", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run",
         "--disable-default-apps", "--hide-scrollbars", "--mute-audio"]
WIDTH, HEIGHT = 800, 600


def _chromium() -> str:
    if not (os.path.isfile(CHROMIUM) and os.access(CHROMIUM, os.X_OK)):
        pytest.fail(f"chromium is not installed at {CHROMIUM}: these tests need it "
                    "(apt-get install -y chromium; or set DRAKE_PINCH_CHROMIUM)")
    return CHROMIUM


def _pixels(png: bytes | Path) -> np.ndarray:
    from io import BytesIO

    from PIL import Image

    data = png.read_bytes() if isinstance(png, Path) else png
    return np.asarray(Image.open(BytesIO(data)).convert("RGB")).astype(int)


def _assert_scene_drawn(img: np.ndarray) -> None:
    """The WebGL canvas shows the pinch: the blue object and the orange tips, among many
    colours (a page without WebGL is a single colour; Meshcat's empty scene is a grey
    gradient)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    colours = len(np.unique(img.reshape(-1, 3), axis=0))
    blue = np.mean((b > r + 60) & (b > 120))  # object, rgb (0.25, 0.55, 0.85)
    orange = np.mean((r > 180) & (g > 80) & (g < 180) & (b < 110))  # tips (0.95, 0.55, 0.2)
    assert colours > 200, f"only {colours} distinct colours: a blank page?"
    assert blue > 0.005, f"object colour on {100 * blue:.2f} % of the pixels"
    assert orange > 0.002, f"tip colour on {100 * orange:.2f} % of the pixels"


def _screenshot_file(url: str, out: Path, tmp: Path, budget_ms: int) -> np.ndarray:
    # Headless chromium's virtual-time screenshot occasionally hangs on a loaded machine (seen
    # once in CI: 60 s on a 1 s budget); a second try with a fresh profile is not a retry of
    # the assertion, only of the browser start.
    for attempt in range(2):
        cmd = [_chromium(), *FLAGS, f"--user-data-dir={tmp / f'profile{attempt}'}",
               f"--window-size={WIDTH},{HEIGHT}", f"--virtual-time-budget={budget_ms}",
               "--run-all-compositor-stages-before-draw", f"--screenshot={out}", url]
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
            break
        except subprocess.TimeoutExpired:
            if attempt == 1:
                raise
    assert out.is_file(), f"chromium wrote no screenshot (rc {p.returncode}): {p.stderr[-2000:]}"
    return _pixels(out)


def _recorded_commands(html: str) -> bytes:
    """The Meshcat commands StaticHtml embeds (base64 msgpack), concatenated."""
    chunks = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return b"".join(base64.b64decode(c) for c in chunks)


def test_recording_html_plays_from_disk(tmp_path):
    _chromium()  # fail before simulating when chromium is missing
    html = tmp_path / "rec.html"
    p = subprocess.run(
        [sys.executable, "-m", "drake_pinch.cli", "run", "paper-parallel", "--duration", "1",
         "--no-progress", "--out", str(tmp_path / "run"), "--html", str(html)],
        capture_output=True, text=True, timeout=120, env={**os.environ, "MPLBACKEND": "Agg"})
    assert p.returncode == 0, p.stderr
    assert html.is_file() and str(html) in p.stdout
    commands = _recorded_commands(html.read_text(encoding="utf-8"))
    assert b"set_animation" in commands, "no recording in the HTML"
    # Animated tracks of Drake's visualizers and of PinchScene's lines and arrows.
    for path in (b"/drake/visualizer/", b"/drake/contact_forces/hydroelastic/",
                 b"/drake/pinch/lines/t1t2", b"/drake/pinch/lines/c1c2/unit",
                 b"/drake/pinch/contact_forces/tip1"):
        assert path in commands.split(b"set_animation", 1)[1], path
    # The run's Meshcat server has exited with its process: the page plays from disk alone.
    _assert_scene_drawn(_screenshot_file(html.as_uri(), tmp_path / "rec.png", tmp_path, 3000))
    # The animation: 1 s long; its first and last frames differ (the fingers start at
    # φ2 - φ1 = 95° and turn the object until φ2 - φ1 = γ_s = 0). Headless virtual time does not
    # drive three.js animations reliably, so seek the frames over the DevTools protocol.
    cdp = _Cdp(_chromium(), tmp_path / "profile-cdp")
    try:
        cdp.open(html.as_uri())
        duration = cdp.wait_js("window.viewer && viewer.animator.duration")
        assert duration == pytest.approx(1.0, abs=0.05)
        frames = []
        for t in (0.0, duration):
            cdp.js(f"viewer.animator.pause(), viewer.animator.seek({t}), true")
            time.sleep(0.5)  # a few animation frames: the viewer renders when dirty
            png = tmp_path / f"frame-{t:.2f}.png"
            png.write_bytes(cdp.screenshot())
            frames.append(_pixels(png))
    finally:
        cdp.close()
    for img in frames:
        _assert_scene_drawn(img)
    moved = np.mean(np.any(np.abs(frames[0] - frames[1]) > 40, axis=2))
    assert moved > 0.02, f"only {100 * moved:.2f} % of the pixels changed: no animation?"


def test_scene_drawn_through_the_drawing_scene_graph(tmp_path):
    """A backend that is not a MultibodyPlant (rolling) draws through backends.drawing: Drake's
    MeshcatVisualizer shows the fingers, tips and object; PinchScene the lines and arrows."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from drake_pinch.backends import CONTACT_SIZE, PlantPorts
    from drake_pinch.backends.drawing import add_drawing
    from drake_pinch.initial import finger_models, pose_for_depths
    from drake_pinch.profiles import profile_for
    from drake_pinch.visualize import add_visualization

    _chromium()
    s = load_scenario("paper-trapezoid")
    q, xo = pose_for_depths(s, [0.004, 0.004])
    profile = profile_for(s.object)
    c, so = np.cos(xo[2]), np.sin(xo[2])
    R = np.array([[c, -so], [so, c]])
    contacts = np.zeros(2 * CONTACT_SIZE)
    for i, finger in enumerate(finger_models(s)):
        p_t = finger.tip(q[3 * i: 3 * i + 3])[0]
        hit = profile.query(R.T @ (p_t - xo[:2]))
        n = -(R @ hit.normal)
        contacts[i * CONTACT_SIZE: (i + 1) * CONTACT_SIZE] = [
            2.0, 0.3, *(xo[:2] + R @ hit.point), *n, s.tips.radius - hit.distance]
    meshcat = start_meshcat()
    builder = DiagramBuilder()
    ports = {}
    for name, value in (("finger_state", np.r_[q, np.zeros(6)]),
                        ("object_state", np.r_[xo, np.zeros(3)]), ("contacts", contacts)):
        ports[name] = builder.AddSystem(ConstantVectorSource(value)).get_output_port()
    drawing = add_drawing(builder, s, ports["finger_state"], ports["object_state"])
    add_visualization(builder, PlantPorts(torque_input=None, scene_graph=drawing.scene_graph,
                                          **ports), s, meshcat)
    diagram = builder.Build()
    diagram.ForcedPublish(diagram.CreateDefaultContext())
    for path in ("visualizer/finger1/finger/link1", "visualizer/finger2/finger/link3",
                 "visualizer/object/object", "pinch/lines/t1t2", "pinch/lines/c1c2",
                 "pinch/contact_forces/tip1", "pinch/contact_points/c2"):
        assert meshcat.HasPath(f"/drake/{path}"), path
    html = tmp_path / "scene.html"
    html.write_text(meshcat.StaticHtml(), encoding="utf-8")
    _assert_scene_drawn(_screenshot_file(html.as_uri(), tmp_path / "scene.png", tmp_path, 1000))


class _Cdp:
    """A chromium driven over the DevTools protocol on a pipe (fds 3 and 4 of the child)."""

    def __init__(self, chromium: str, profile: Path):
        import fcntl

        to_r, to_w = os.pipe()
        from_r, from_w = os.pipe()
        # Above fd 4, so that dup2 onto 3 and 4 in the child cannot clobber one another.
        child_in = fcntl.fcntl(to_r, fcntl.F_DUPFD_CLOEXEC, 10)
        child_out = fcntl.fcntl(from_w, fcntl.F_DUPFD_CLOEXEC, 10)

        def fds():
            os.dup2(child_in, 3)
            os.dup2(child_out, 4)

        self.proc = subprocess.Popen(
            [chromium, *FLAGS, f"--user-data-dir={profile}", "--remote-debugging-pipe",
             f"--window-size={WIDTH},{HEIGHT}", "about:blank"],
            preexec_fn=fds, close_fds=False, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL)
        for fd in (to_r, from_w, child_in, child_out):
            os.close(fd)
        self._w, self._r = to_w, from_r
        self._buf = b""
        self._id = 0
        self.session = None

    def _next(self, deadline: float) -> dict:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._r], [], [], left)[0]:
                raise TimeoutError("chromium did not answer")
            data = os.read(self._r, 1 << 20)
            if not data:
                raise RuntimeError("chromium closed the DevTools pipe")
            self._buf += data
        msg, self._buf = self._buf.split(b"\0", 1)
        return json.loads(msg)

    def send(self, method: str, params: dict | None = None, timeout: float = 20.0) -> dict:
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params or {}}
        if self.session:
            msg["sessionId"] = self.session
        os.write(self._w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            reply = self._next(deadline)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})

    def open(self, url: str) -> None:
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        self.session = self.send("Target.attachToTarget",
                                 {"targetId": target, "flatten": True})["sessionId"]
        self.send("Emulation.setDeviceMetricsOverride",
                  {"width": WIDTH, "height": HEIGHT, "deviceScaleFactor": 1, "mobile": False})
        self.send("Page.navigate", {"url": url})

    def js(self, expression: str):
        r = self.send("Runtime.evaluate", {"expression": expression, "returnByValue": True})
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expression}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def wait_js(self, expression: str, timeout: float = 30.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = self.js(expression)
            if value:
                return value
            time.sleep(0.2)
        raise TimeoutError(f"never true: {expression}")

    def screenshot(self) -> bytes:
        return base64.b64decode(self.send("Page.captureScreenshot", {"format": "png"})["data"])

    def close(self) -> None:
        try:
            self.send("Browser.close", timeout=5)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._w)
        os.close(self._r)


LABELS_JS = "[...document.querySelectorAll('.property-name')].map(e => e.textContent)"


def _click_js(label: str) -> str:
    return (f"[...document.querySelectorAll('li.cr.function')].find("
            f"li => li.textContent.trim() === {json.dumps(label)}).querySelector('.button')"
            ".click(), true")


def test_live_view_page_has_working_controls(tmp_path):
    chromium = _chromium()
    meshcat = start_meshcat()
    seen = {"gamma": [], "times": []}
    report = {}
    steps = {"n": 0}

    url = meshcat.web_url()  # Meshcat may only be called from the thread that made it

    def browser():
        cdp = _Cdp(chromium, tmp_path / "profile")
        try:
            cdp.open(url)
            cdp.wait_js(f"{LABELS_JS}.includes({json.dumps(STOP_BUTTON)})")
            report["labels"] = cdp.js(LABELS_JS)
            cdp.js("document.querySelector('.close-button').click(), true")  # Open Controls
            cdp.wait_js("document.querySelector('.dg.main:not(.closed)') !== null")
            time.sleep(1.0)  # let the scene arrive and render
            report["png"] = cdp.screenshot()
            # Move the γ_s slider as a user would (dat.GUI calls Meshcat back on change).
            cdp.js(f"viewer.gui_controllers[{json.dumps(GAMMA_SLIDER)}].setValue(30), true")
            _wait(lambda: seen["gamma"] and abs(seen["gamma"][-1] - np.radians(30)) < 1e-9)
            t_before = seen["times"][-1]
            cdp.js(_click_js(RESET_BUTTON))
            _wait(lambda: seen["times"][-1] < t_before)
            n = steps["n"]
            _wait(lambda: steps["n"] > n + 2)  # running again after the reset
            cdp.js(_click_js(STOP_BUTTON))
        except BaseException as e:  # reported by the test below
            report["error"] = repr(e)
        finally:
            cdp.close()

    def on_step(pd, context):
        c = pd.controller
        seen["gamma"].append(c.GetInputPort("gamma_s").Eval(c.GetMyContextFromRoot(context))[0])
        seen["times"].append(context.get_time())
        steps["n"] += 1
        return "error" in report  # the browser side failed: end the view now

    thread = threading.Thread(target=browser, daemon=True)
    thread.start()
    try:
        out = run_view(load_scenario("paper-parallel"), meshcat, max_time=60.0,
                       on_step=on_step, log=None)
    finally:
        thread.join(timeout=30)
    assert "error" not in report, report["error"]
    assert out.reason == "stopped", out.reason
    assert out.resets == 1
    for label in (GAMMA_SLIDER, FD_SLIDER, STOP_BUTTON, RESET_BUTTON):
        assert label in report["labels"], (label, report["labels"])
    shot = tmp_path / "live.png"
    shot.write_bytes(report["png"])
    _assert_scene_drawn(_pixels(shot))


def _wait(predicate, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError("the view did not react")
        time.sleep(0.05)
