"""Meshcat pages in a real browser: Debian's headless chromium with SwiftShader WebGL, driven
through Selenium WebDriver and Debian's chromedriver (the one built with that chromium).

- A `drake-pinch run --html` recording, opened from file:// after its Meshcat server is gone:
  the scene is drawn, and the animation's first and last frames differ.
- A plant without a SceneGraph of its own, drawn through backends.drawing, from a static page.
- The live page of a running view: the test reads the controls from the DOM, takes a
  screenshot, moves the γ_s slider and clicks Reset and Stop.

chromium and chromedriver are required (CI installs them: apt-get install -y chromium
chromium-driver); without them these tests fail. Selenium is given chromedriver's path, so its
Selenium Manager never runs (it would try to download a driver; this machine has no internet).
"""

import base64
import json
import os
import re
import shutil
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

pytestmark = [pytest.mark.browser, pytest.mark.slow]

CHROMIUM = os.environ.get("DRAKE_PINCH_CHROMIUM", "/usr/bin/chromium")
# WebGL without a GPU: ANGLE on SwiftShader. This machine has no internet: no background
# requests, no component updates, no first-run work; a fresh profile for every run.
FLAGS = ["--headless=new", "--no-sandbox", "--enable-unsafe-swiftshader", "--use-gl=angle",
         "--use-angle=swiftshader", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run",
         "--disable-default-apps", "--hide-scrollbars", "--mute-audio"]
WIDTH, HEIGHT = 800, 600


def _chromium() -> str:
    if not (os.path.isfile(CHROMIUM) and os.access(CHROMIUM, os.X_OK)):
        pytest.fail(f"chromium is not installed at {CHROMIUM}: these tests need it "
                    "(apt-get install -y chromium; or set DRAKE_PINCH_CHROMIUM)")
    return CHROMIUM


def _chromedriver() -> str:
    path = os.environ.get("DRAKE_PINCH_CHROMEDRIVER") or shutil.which("chromedriver")
    if not path:
        pytest.fail("chromedriver is not on PATH: these tests need it (apt-get install -y "
                    "chromium-driver; or set DRAKE_PINCH_CHROMEDRIVER)")
    return path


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


def _recorded_commands(html: str) -> bytes:
    """The Meshcat commands StaticHtml embeds (base64 msgpack), concatenated."""
    chunks = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return b"".join(base64.b64decode(c) for c in chunks)


def test_recording_html_plays_from_disk(tmp_path):
    _chromium(), _chromedriver()  # fail before simulating when either is missing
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
    # The animation: 1 s long; its first and last frames differ (the fingers start at
    # φ2 - φ1 = 95° and turn the object until φ2 - φ1 = γ_s = 0): seek them and compare.
    browser = _Browser(tmp_path / "profile")
    try:
        browser.open(html.as_uri())
        duration = browser.wait_js("window.viewer && viewer.animator.duration")
        assert duration == pytest.approx(1.0, abs=0.05)
        time.sleep(1.0)  # a few animation frames: the viewer renders when dirty
        _assert_scene_drawn(_pixels(browser.screenshot()))
        frames = []
        for t in (0.0, duration):
            browser.js(f"viewer.animator.pause(), viewer.animator.seek({t}), true")
            time.sleep(0.5)
            png = tmp_path / f"frame-{t:.2f}.png"
            png.write_bytes(browser.screenshot())
            frames.append(_pixels(png))
    finally:
        browser.close()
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
    from drake_pinch.fingers.kinematics import finger_models
    from drake_pinch.initial import pose_for_depths
    from drake_pinch.profiles import profile_for
    from drake_pinch.visualize import add_visualization

    _chromium(), _chromedriver()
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
    _assert_scene_drawn(_screenshot_page(html.as_uri(), tmp_path))


class _Browser:
    """A headless chromium under Selenium, with a fresh profile in `profile`."""

    def __init__(self, profile: Path):
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service

        options = webdriver.ChromeOptions()
        options.binary_location = _chromium()
        for flag in (*FLAGS, f"--user-data-dir={profile}", f"--window-size={WIDTH},{HEIGHT}"):
            options.add_argument(flag)
        self.driver = webdriver.Chrome(service=Service(executable_path=_chromedriver()),
                                       options=options)
        self.driver.set_script_timeout(20)
        # The page's viewport, not the window, is WIDTH × HEIGHT (as a screenshot sees it).
        self.driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {
            "width": WIDTH, "height": HEIGHT, "deviceScaleFactor": 1, "mobile": False})

    def open(self, url: str) -> None:
        self.driver.get(url)

    def js(self, expression: str):
        return self.driver.execute_script(f"return ({expression});")

    def wait_js(self, expression: str, timeout: float = 30.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = self.js(expression)
            if value:
                return value
            time.sleep(0.2)
        raise TimeoutError(f"never true: {expression}")

    def screenshot(self) -> bytes:
        return self.driver.get_screenshot_as_png()

    def close(self) -> None:
        self.driver.quit()


def _screenshot_page(url: str, tmp: Path, wait_js: str = "!!window.viewer") -> np.ndarray:
    """Opens `url`, waits until `wait_js` holds and a second of frames has been drawn, and
    returns the screenshot's pixels."""
    browser = _Browser(tmp / "profile-shot")
    try:
        browser.open(url)
        browser.wait_js(wait_js)
        time.sleep(1.0)  # the viewer renders on animation frames: let a few pass
        return _pixels(browser.screenshot())
    finally:
        browser.close()


LABELS_JS = "[...document.querySelectorAll('.property-name')].map(e => e.textContent)"


def _click_js(label: str) -> str:
    return (f"[...document.querySelectorAll('li.cr.function')].find("
            f"li => li.textContent.trim() === {json.dumps(label)}).querySelector('.button')"
            ".click(), true")


def test_live_view_page_has_working_controls(tmp_path):
    _chromium(), _chromedriver()
    meshcat = start_meshcat()
    seen = {"gamma": [], "times": []}
    report = {}
    steps = {"n": 0}

    url = meshcat.web_url()  # Meshcat may only be called from the thread that made it

    def browser():
        browser = None
        try:
            browser = _Browser(tmp_path / "profile")
            browser.open(url)
            browser.wait_js(f"{LABELS_JS}.includes({json.dumps(STOP_BUTTON)})")
            report["labels"] = browser.js(LABELS_JS)
            browser.js("document.querySelector('.close-button').click(), true")  # Open Controls
            browser.wait_js("document.querySelector('.dg.main:not(.closed)') !== null")
            time.sleep(1.0)  # let the scene arrive and render
            report["png"] = browser.screenshot()
            # Move the γ_s slider as a user would (dat.GUI calls Meshcat back on change).
            browser.js(f"viewer.gui_controllers[{json.dumps(GAMMA_SLIDER)}].setValue(30), true")
            _wait(lambda: seen["gamma"] and abs(seen["gamma"][-1] - np.radians(30)) < 1e-9)
            t_before = seen["times"][-1]
            browser.js(_click_js(RESET_BUTTON))
            _wait(lambda: seen["times"][-1] < t_before)
            n = steps["n"]
            _wait(lambda: steps["n"] > n + 2)  # running again after the reset
            browser.js(_click_js(STOP_BUTTON))
        except BaseException as e:  # reported by the test below
            report["error"] = repr(e)
        finally:
            if browser is not None:
                browser.close()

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
