"""Meshcat in headless Chromium: seek a saved replay's animation, hide paths, take screenshots,
or click a live Meshcat's buttons.

Used by the real-browser test (``tests/test_meshcat_browser.py``) and to regenerate the replay
figure (``examples/figures/handover_replay_contact.png``: a 3.5 s default run, at t = 3.0 s)::

    python -m handover_drake.handover.replay_browser out/handover_replay.html 2.9 frame.png

Chromium (Debian's ``chromium``) is driven through the DevTools protocol over
``--remote-debugging-pipe``: JSON messages on the child's file descriptors 3 and 4.  So the
control channel is two pipes, not a socket, and nothing but the standard library is needed; the
page itself is a local file (Meshcat's static HTML is self-contained), so the browser needs no
network at all (it is also started with its background networking off); a live Meshcat page
comes from its server on localhost.

Meshcat's viewer exposes ``viewer`` globally; its ``animator`` has ``pause()`` and ``seek(t)``
(seconds of animation time, i.e. simulated time for a recording made by
``MeshcatVisualizer.StartRecording``).  The scene tree's nodes are found with
``viewer.scene_tree.find([...])``.
"""

import base64
import fcntl
import io
import json
import os
import select
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

import numpy as np

CHROMIUM_FLAGS = (
    "--headless=new", "--no-sandbox", "--enable-unsafe-swiftshader", "--disable-gpu", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-default-apps", "--disable-extensions", "--mute-audio", "--hide-scrollbars",
)
"""Flags for a headless, offline, software-rendered (SwiftShader WebGL) Chromium."""


def find_chromium() -> Optional[str]:
    """The Chromium executable (``$CHROMIUM``, else ``chromium`` / ``chromium-browser`` on PATH), or None."""
    explicit = os.environ.get("CHROMIUM")
    if explicit:
        return explicit if shutil.which(explicit) else None
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    return None


class ReplayBrowser:
    """One headless Chromium page showing Meshcat (a context manager).

    ``target`` is a saved replay (a path) or a live Meshcat's ``web_url()`` (on localhost).
    ``width`` x ``height`` is the viewport in CSS pixels (device scale factor 1, so a screenshot
    has exactly that many pixels).  For a replay, on entry the page is loaded and every recorded
    command has been applied (the animation exists); the animation is paused at time 0 and
    Meshcat's control panel is hidden, so screenshots show only the 3-D scene.  For a live page
    (``replay=False``) entry waits until the viewer exists and keeps the control panel.
    """

    def __init__(self, target, width: int = 1280, height: int = 800, chromium: Optional[str] = None,
                 timeout: float = 120.0, replay: bool = True):
        text = str(target)
        self.url = text if text.startswith(("http://", "https://")) else Path(target).resolve().as_uri()
        self.replay = bool(replay)
        self.width, self.height = int(width), int(height)
        self.chromium = chromium or find_chromium()
        if self.chromium is None:
            raise FileNotFoundError("Chromium not found (install Debian's 'chromium' or set $CHROMIUM)")
        self.timeout = float(timeout)
        self._process = None
        self._profile = None
        self._next_id = 0
        self._buffer = b""
        self._session = None

    # --- lifecycle -------------------------------------------------------------------------

    def __enter__(self):
        self._profile = tempfile.mkdtemp(prefix="handover_chromium_")
        # Our ends: write commands to to_child_w, read replies from from_child_r.  Chromium reads
        # commands on fd 3 and writes replies on fd 4; dup2 in the child puts the pipes there
        # (os.dup2 makes the copies inheritable; every other descriptor of ours is not, PEP 446).
        to_child_r, to_child_w = os.pipe()
        from_child_r, from_child_w = os.pipe()

        def _child_fds():
            # Copy both above 10 first, so neither dup2 below overwrites the other's source.
            high_r = fcntl.fcntl(to_child_r, fcntl.F_DUPFD, 10)
            high_w = fcntl.fcntl(from_child_w, fcntl.F_DUPFD, 10)
            os.dup2(high_r, 3)
            os.dup2(high_w, 4)

        command = [self.chromium, *CHROMIUM_FLAGS, f"--user-data-dir={self._profile}",
                   "--remote-debugging-pipe", f"--window-size={self.width},{self.height}", "about:blank"]
        self._process = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                         stderr=subprocess.DEVNULL, close_fds=False, preexec_fn=_child_fds)
        os.close(to_child_r)
        os.close(from_child_w)
        self._write, self._read = to_child_w, from_child_r
        try:
            self._open_page()
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc):
        if self._process is not None:
            try:
                self._send("Browser.close", session=False)
            except Exception:
                pass
            try:
                self._process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait()
            for fd in (self._write, self._read):
                try:
                    os.close(fd)
                except OSError:
                    pass
            self._process = None
        if self._profile:
            shutil.rmtree(self._profile, ignore_errors=True)
            self._profile = None
        return False

    # --- DevTools protocol over the pipe ---------------------------------------------------

    def _send(self, method: str, params: Optional[dict] = None, session: bool = True) -> dict:
        """Send one command and wait for its reply (events in between are dropped)."""
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params or {}}
        if session and self._session:
            message["sessionId"] = self._session
        os.write(self._write, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + self.timeout
        while True:
            reply = self._receive(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"Chromium {method}: {reply['error']}")
                return reply.get("result", {})

    def _receive(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("Chromium did not answer in time")
            ready, _, _ = select.select([self._read], [], [], left)
            if ready:
                chunk = os.read(self._read, 1 << 20)
                if not chunk:
                    raise RuntimeError("Chromium closed the DevTools pipe (did it crash?)")
                self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    def _open_page(self):
        target = self._send("Target.createTarget", {"url": "about:blank"}, session=False)["targetId"]
        self._session = self._send("Target.attachToTarget", {"targetId": target, "flatten": True},
                                   session=False)["sessionId"]
        self._send("Emulation.setDeviceMetricsOverride",
                   {"width": self.width, "height": self.height, "deviceScaleFactor": 1, "mobile": False})
        self._send("Page.enable")
        self._send("Page.navigate", {"url": self.url})
        if not self.replay:
            self.wait_for("typeof viewer !== 'undefined' && document.readyState === 'complete'")
            return
        # The static HTML applies its recorded commands from data: URLs asynchronously; the
        # animation ("set_animation") comes last, so wait until the animator holds its actions.
        self.wait_for("typeof viewer !== 'undefined' && viewer.animator && viewer.animator.actions.length > 0"
                      " && document.readyState === 'complete'")
        self.evaluate("viewer.animator.pause(); viewer.gui.domElement.style.display = 'none'; true")
        self.seek(0.0)

    # --- page helpers ----------------------------------------------------------------------

    def evaluate(self, expression: str):
        """The value of a JavaScript expression in the page (awaited if it is a promise)."""
        result = self._send("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                                 "awaitPromise": True})
        if "exceptionDetails" in result:
            raise RuntimeError(f"JavaScript error in {expression!r}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def wait_for(self, condition: str, timeout: Optional[float] = None):
        """Poll a JavaScript condition until it is true."""
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while not self.evaluate(f"!!({condition})"):
            if time.monotonic() > deadline:
                raise TimeoutError(f"page never satisfied: {condition}")
            time.sleep(0.1)

    @property
    def duration(self) -> float:
        """The animation's length [s]."""
        return float(self.evaluate("viewer.animator.duration"))

    def seek(self, t: float):
        """Show the animation at time ``t`` [s] (paused)."""
        self.evaluate(f"viewer.animator.pause(); viewer.animator.seek({float(t)!r});"
                      f" viewer.animator.display_progress({float(t)!r}); viewer.set_dirty(); true")

    def set_visible(self, path: str, visible: bool):
        """Show or hide a Meshcat path (e.g. ``/drake/visualizer``); ``visible`` is not animated here."""
        parts = json.dumps([p for p in path.split("/") if p])
        self.evaluate(f"viewer.scene_tree.find({parts}).set_property('visible', {str(bool(visible)).lower()});"
                      " viewer.set_dirty(); true")

    def has_path(self, path: str) -> bool:
        """Whether the scene tree has an object at ``path`` (with geometry below it)."""
        parts = json.dumps([p for p in path.split("/") if p])
        return bool(self.evaluate(
            f"(() => {{ let node = viewer.scene_tree; for (const p of {parts}) {{"
            " if (!(p in node.children)) return false; node = node.children[p]; }"
            " let n = 0; node.object.traverse(o => { if (o.isMesh) n++; }); return n > 0; })()"))

    def click_button(self, name: str):
        """Click a Meshcat button (``Meshcat.AddButton``) of a live page, as its GUI would."""
        self.wait_for(f"viewer.gui_controllers && {json.dumps(name)} in viewer.gui_controllers")
        self.evaluate(f"viewer.gui_controllers[{json.dumps(name)}].object[{json.dumps(name)}](); true")

    def property_of(self, path: str, expression: str):
        """A JavaScript expression evaluated on the three.js object at a Meshcat path, e.g.
        ``property_of("/handover/markers/left", "visible")`` (the group at that path)."""
        parts = json.dumps([p for p in path.split("/") if p])
        return self.evaluate(f"(() => {{ const o = viewer.scene_tree.find({parts}).object; return o.{expression}; }})()")

    def screenshot(self) -> np.ndarray:
        """The viewport as an (height, width, 3) uint8 RGB array, rendered now."""
        from PIL import Image

        # Render synchronously (the page's own loop renders only when dirty, on the next frame).
        self.evaluate("viewer.render(); true")
        data = self._send("Page.captureScreenshot", {"format": "png", "fromSurface": True})["data"]
        image = Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB")
        return np.asarray(image)


def save_frame(html_path, t: float, png_path, width: int = 1280, height: int = 800) -> None:
    """Save the replay ``html_path`` at animation time ``t`` [s] as a PNG."""
    from PIL import Image

    with ReplayBrowser(html_path, width, height) as browser:
        browser.seek(t)
        image = browser.screenshot()
    Path(png_path).parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(png_path)


if __name__ == "__main__":  # python -m handover_drake.handover.replay_browser REPLAY.html T OUT.png
    if len(sys.argv) != 4:
        sys.exit("usage: python -m handover_drake.handover.replay_browser REPLAY.html T OUT.png")
    save_frame(sys.argv[1], float(sys.argv[2]), sys.argv[3])
