"""Render a replay page (``robot.html``, cosim.viewer) in headless Chromium, through the DevTools protocol.

    python tools/render_replay.py out/obstacle_nonconvex/robot.html --time 6.5 --png docs/img/robot.png

Chromium is started with ``--headless=new --no-sandbox --use-angle=swiftshader
--enable-unsafe-swiftshader`` (WebGL on the CPU) and a DevTools port;
``--screenshot`` alone can save the page before WebGL has drawn. The page's
animation is paused and moved to the requested simulated time
(``viewer.animator.seek``), then the page (or only the WebGL canvas) is
captured. Every URL the page requests is recorded (``requests``), so a caller
can check that the page loads nothing from outside. Needs the ``chromium``
Debian package (or Chrome) and ``websocket-client`` (the ``test`` extra).
"""

from __future__ import annotations

import argparse
import base64
import json
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_chromium() -> str | None:
    """The first Chromium-like browser on PATH, or None."""
    return next((p for p in (shutil.which(b) for b in BROWSERS) if p), None)


class HeadlessChromium:
    """One headless Chromium with one page, driven over the DevTools websocket (a context manager)."""

    def __init__(self, width: int = 1280, height: int = 760, timeout_s: float = 30.0,
                 browser: str | None = None) -> None:
        self.browser = browser or find_chromium()
        if self.browser is None:
            raise FileNotFoundError(f"no Chromium on PATH (looked for {', '.join(BROWSERS)}): "
                                    "apt-get install chromium")
        self.width, self.height, self.timeout_s = width, height, timeout_s
        self.requests: list[str] = []  # every URL the page asked for (Network.requestWillBeSent)
        self.console_errors: list[str] = []
        self._id = 0
        self._proc: subprocess.Popen | None = None
        self._tmp: tempfile.TemporaryDirectory | None = None
        self._ws: Any = None

    def __enter__(self) -> "HeadlessChromium":
        import websocket  # websocket-client

        self._tmp = tempfile.TemporaryDirectory(prefix="replay_chromium_", ignore_cleanup_errors=True)
        profile = Path(self._tmp.name)
        self._proc = subprocess.Popen(
            [self.browser, "--headless=new", "--no-sandbox", "--use-angle=swiftshader",
             "--enable-unsafe-swiftshader", "--disable-gpu-sandbox", "--no-first-run",
             "--no-default-browser-check", "--disable-extensions", "--mute-audio",
             f"--window-size={self.width},{self.height}", "--remote-debugging-port=0",
             "--remote-allow-origins=*", f"--user-data-dir={profile}", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
        port_file = profile / "DevToolsActivePort"
        deadline = time.monotonic() + self.timeout_s
        while not (port_file.is_file() and port_file.read_text().strip()):
            if self._proc.poll() is not None or time.monotonic() > deadline:
                self.close()
                raise RuntimeError(f"{self.browser} did not open its DevTools port (exit {self._proc.returncode})")
            time.sleep(0.05)
        port = int(port_file.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=self.timeout_s) as r:
            pages = [t for t in json.load(r) if t.get("type") == "page"]
        self._ws = websocket.create_connection(pages[0]["webSocketDebuggerUrl"], timeout=self.timeout_s,
                                               suppress_origin=True)
        for domain in ("Page", "Network", "Runtime"):
            self.call(f"{domain}.enable")
        # the viewport itself (--window-size also counts the headless window's frame)
        self.call("Emulation.setDeviceMetricsOverride", width=self.width, height=self.height,
                  deviceScaleFactor=1, mobile=False)
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        if self._ws is not None:
            try:  # a graceful exit, so its helper processes are gone before the profile is removed
                self._ws.send(json.dumps({"id": self._id + 1, "method": "Browser.close", "params": {}}))
            except Exception:  # noqa: BLE001 (already gone: terminate below)
                pass
            self._ws.close()
            self._ws = None
        if self._proc is not None and self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        """Send one DevTools command and return its result (events on the way are recorded)."""
        self._id += 1
        my_id = self._id
        self._ws.send(json.dumps({"id": my_id, "method": method, "params": params}))
        while True:
            msg = json.loads(self._ws.recv())
            if msg.get("id") == my_id:
                if "error" in msg:
                    raise RuntimeError(f"DevTools {method}: {msg['error']}")
                return msg.get("result", {})
            self._event(msg)

    def _event(self, msg: dict[str, Any]) -> None:
        method, p = msg.get("method"), msg.get("params", {})
        if method == "Network.requestWillBeSent":
            self.requests.append(p["request"]["url"])
        elif method == "Runtime.exceptionThrown":
            self.console_errors.append(json.dumps(p.get("exceptionDetails", {}))[:500])
        elif method == "Runtime.consoleAPICalled" and p.get("type") == "error":
            self.console_errors.append(" ".join(str(a.get("value", a.get("description", ""))) for a in p["args"]))

    def evaluate(self, expression: str, await_promise: bool = False) -> Any:
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=await_promise)
        if "exceptionDetails" in r:
            raise RuntimeError(f"page script failed: {expression[:80]}: {r['exceptionDetails'].get('text')} "
                               f"{r['exceptionDetails'].get('exception', {}).get('description', '')}")
        return r.get("result", {}).get("value")

    def open(self, page: str | Path) -> None:
        """Load a local page and wait until its replay commands have been applied."""
        url = Path(page).resolve().as_uri()
        self.call("Page.navigate", url=url)
        deadline = time.monotonic() + self.timeout_s
        while self.evaluate("typeof replay_ready !== 'undefined' && replay_ready === true") is not True:
            if time.monotonic() > deadline:
                raise RuntimeError(f"{page}: the replay did not finish loading in {self.timeout_s} s "
                                   f"(page errors: {self.console_errors})")
            time.sleep(0.1)
        self.frames(2)

    def frames(self, n: int = 2) -> None:
        """Let the page draw ``n`` animation frames."""
        for _ in range(n):
            self.evaluate("new Promise(r => requestAnimationFrame(() => r(true)))", await_promise=True)

    def seek(self, t: float) -> None:
        """Pause the replay and move it to simulated time ``t`` [s]."""
        self.evaluate(f"viewer.animator.pause(); viewer.animator.seek({float(t)!r}); "
                      f"viewer.animator.display_progress({float(t)!r}); true")
        self.frames(2)

    def camera(self, offset: tuple[float, float, float]) -> None:
        """Put the camera at ``offset`` [m] (world axes) from the point it orbits (the followed robot)."""
        x, y, z = (float(v) for v in offset)  # meshcat's camera sits in a y-up frame: (x, z, -y)
        self.evaluate(f'viewer.set_property(["Cameras", "default", "rotated", "<object>"], "position", '
                      f'[{x!r}, {z!r}, {-y!r}]); viewer.controls.update(); true')
        self.frames(2)

    def duration(self) -> float:
        return float(self.evaluate("viewer.animator.duration"))

    def canvas_png(self) -> bytes:
        """The WebGL canvas alone, rendered now (meshcat's capture_image), as PNG bytes."""
        url = self.evaluate("viewer.capture_image()")
        return base64.b64decode(url.split(",", 1)[1])

    def screenshot_png(self, open_controls: bool = True) -> bytes:
        """The whole page (canvas, legend and, opened, meshcat's controls), as PNG bytes."""
        if open_controls:
            self.evaluate("viewer.gui.open(); true")
            self.frames(2)
        return base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("page", help="a robot.html written by `ismpc-cosim run ... --viewer html`")
    ap.add_argument("--time", type=float, default=None, help="simulated time to show [s] (default: the middle)")
    ap.add_argument("--png", required=True, help="where to write the screenshot")
    ap.add_argument("--size", default="1280x760", help="window size WxH [px]")
    ap.add_argument("--canvas-only", action="store_true", help="only the 3D canvas (no legend, no controls)")
    ap.add_argument("--camera", default=None, metavar="X,Y,Z",
                    help="camera offset from the followed robot, world axes [m] (default: the page's)")
    args = ap.parse_args(argv)
    w, h = (int(v) for v in args.size.lower().split("x"))
    try:
        with HeadlessChromium(w, h) as chrome:
            chrome.open(args.page)
            t = args.time if args.time is not None else 0.5 * chrome.duration()
            chrome.seek(t)
            if args.camera:
                chrome.camera(tuple(float(v) for v in args.camera.split(",")))
            Path(args.png).write_bytes(chrome.canvas_png() if args.canvas_only else chrome.screenshot_png())
            outside = [u for u in chrome.requests if not u.startswith(("file:", "data:", "about:", "blob:"))]
    except (FileNotFoundError, RuntimeError) as e:
        print(f"render_replay: {e}", file=sys.stderr)
        return 3
    print(f"{args.png}: {args.page} at t = {t:.2f} s" + (f"; requests outside the page: {outside}" if outside else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
