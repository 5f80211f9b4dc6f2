"""Headless Chromium driven over the Chrome DevTools protocol: screenshots of the viewer.

Used by `motionprior serve --screenshot` and the viewer's tests. Only the standard library and
`websockets` (a viser dependency) are needed; Chromium comes from Debian's `chromium` package
(scripts/install_viz_deps.sh). WebGL runs on Chromium's software rasteriser (no GPU).
"""

from __future__ import annotations

import base64
import io
import json
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--hide-scrollbars", "--mute-audio")
# Mantine notifications (viser's "software WebGL rendering detected" among them) cover the view
HIDE_NOTIFICATIONS = ("document.querySelectorAll('.mantine-Notifications-root')"
                      ".forEach(e => e.style.display = 'none')")


def find_chromium() -> str | None:
    return next((p for p in map(shutil.which, CHROMIUM_NAMES) if p), None)


class Chromium:
    """One headless browser with a fresh profile and one page; a context manager."""

    def __init__(self, width: int = 1280, height: int = 720, executable: str | None = None,
                 start_timeout: float = 30.0):
        from websockets.sync.client import connect

        exe = executable or find_chromium()
        if exe is None:
            raise RuntimeError("chromium not found; install it with scripts/install_viz_deps.sh")
        self._profile = Path(tempfile.mkdtemp(prefix="motionprior-chromium-"))
        self._proc = subprocess.Popen(
            [exe, *FLAGS, f"--user-data-dir={self._profile}", f"--window-size={width},{height}",
             "--remote-debugging-address=127.0.0.1", "--remote-debugging-port=0", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self._id = 0
        try:
            port = self._devtools_port(start_timeout)
            pages = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list"))
            page = next(p for p in pages if p["type"] == "page")
            self._ws = connect(page["webSocketDebuggerUrl"], max_size=None,
                               open_timeout=start_timeout)
            self.call("Page.enable")
            # the window size includes browser chrome; fix the page's own viewport instead
            self.call("Emulation.setDeviceMetricsOverride", width=width, height=height,
                      deviceScaleFactor=1, mobile=False)
        except BaseException:
            self.close()
            raise

    def _devtools_port(self, timeout: float) -> int:
        # Chromium writes the port it picked into the profile folder once it listens
        path = self._profile / "DevToolsActivePort"
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self._proc.poll() is not None:
                raise RuntimeError(f"chromium exited with status {self._proc.returncode}")
            if path.exists() and path.read_text().strip():
                return int(path.read_text().split()[0])
            time.sleep(0.1)
        raise RuntimeError(f"chromium did not open its DevTools port within {timeout:.0f} s")

    def call(self, method: str, timeout: float = 60.0, **params) -> dict:
        """Send a DevTools command and wait for its reply (events in between are dropped)."""
        self._id += 1
        self._ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        deadline = time.monotonic() + timeout
        while True:
            msg = json.loads(self._ws.recv(timeout=max(deadline - time.monotonic(), 0.01)))
            if msg.get("id") == self._id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error'].get('message')}")
                return msg.get("result", {})

    def navigate(self, url: str) -> None:
        self.call("Page.navigate", url=url)

    def evaluate(self, expression: str):
        return self.call("Runtime.evaluate", expression=expression,
                         returnByValue=True).get("result", {}).get("value")

    def screenshot(self) -> np.ndarray:
        """(H, W, 3) uint8 RGB of the page."""
        from PIL import Image

        data = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))

    def settled_screenshot(self, timeout: float = 60.0, interval: float = 0.5, repeats: int = 3,
                           differs_from: np.ndarray | None = None) -> np.ndarray:
        """A screenshot once `repeats` in a row are equal and not one flat colour (the page has
        loaded and drawn; the software renderer can show a half-applied update for a frame or
        two) and, if given, it differs from `differs_from` (an update has arrived)."""
        deadline = time.monotonic() + timeout
        same = 0
        prev = None
        while True:
            self.evaluate(HIDE_NOTIFICATIONS)
            img = self.screenshot()
            same = same + 1 if prev is not None and np.array_equal(img, prev) else 1
            changed = differs_from is None or not np.array_equal(img, differs_from)
            if same >= repeats and changed and bool((img != img[0, 0]).any()):
                return img
            if time.monotonic() > deadline:
                raise TimeoutError("the page did not settle on a new image")
            prev = img
            time.sleep(interval)

    def close(self) -> None:
        ws = getattr(self, "_ws", None)
        if ws is not None:
            ws.close()
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> Chromium:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
