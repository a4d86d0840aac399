"""The README's screenshots of the two viewers, taken in headless Chromium (Debian's
``chromium``; WebGL through SwiftShader), made the way a user opens them: the Meshcat page
(``taichi-lube view --html``) at the frame it opens on, the cycle's peak film pressure, and 10
frames (100 deg) later (``meshcat-frame0.png``, ``meshcat-frame10.png``); and Rerun's web
viewer (``taichi-lube record --serve``) with the recording of the same result, which opens at
that peak too (``rerun.png``).

    taichi-lube run --out run
    python examples/screenshots.py run/results.nc [--out docs/img] [--wait 60] [--only meshcat|rerun]

Rerun's viewer does not render under Chromium's ``--virtual-time-budget`` (it stops at its
loading screen), so it is driven over the DevTools protocol instead: open the page, wait
``--wait`` seconds of real time (45 to 50 s on 2 busy cores), take the screenshot. The page is
the address ``record --serve`` prints: the WebGL renderer (Rerun's WebGPU renderer fails in a
software-rendered browser) and an empty examples manifest (offline, the viewer would fetch its
online list). The console's errors are reported; ``--strict`` makes any of them an error.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request

FLAGS = ["--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
         "--disable-background-networking", "--disable-component-update", "--no-first-run"]
SIZE = (1400, 900)


def chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        raise SystemExit("screenshots.py: needs Debian's chromium (apt-get install chromium)")
    return exe


def meshcat_shots(nc, out, frames=(0, 10)):
    """The Meshcat page of ``nc`` at ``#frame=N`` for each of ``frames`` (0: the frame it opens
    on) as ``out/meshcat-frame<N>.png``; returns their paths."""
    with tempfile.TemporaryDirectory() as tmp:
        html = os.path.join(tmp, "cycle.html")
        subprocess.run([sys.executable, "-m", "taichi_lube.cli", "view", nc, "--html", html], check=True,
                       stdout=subprocess.DEVNULL)
        paths = []
        for n in frames:
            png = os.path.abspath(os.path.join(out, f"meshcat-frame{n}.png"))
            subprocess.run([chromium(), *FLAGS, f"--user-data-dir={tmp}/profile{n}", f"--window-size={SIZE[0]},{SIZE[1]}",
                            "--virtual-time-budget=10000", f"--screenshot={png}", f"file://{html}#frame={n}"],
                           capture_output=True, timeout=180, check=True)
            paths.append(png)
    return paths


def _cdp(ws_url, url, wait):
    """Open ``url`` in the page behind ``ws_url`` (DevTools), wait ``wait`` s, and return (the
    screenshot's PNG bytes, the console's error messages)."""
    from tornado.ioloop import IOLoop
    from tornado.websocket import websocket_connect

    async def drive():
        conn = await websocket_connect(ws_url, max_message_size=64 << 20)
        ids, errors = iter(range(1, 1 << 30)), []

        async def call(method, **params):
            k = next(ids)
            conn.write_message(json.dumps({"id": k, "method": method, "params": params}))
            while True:
                msg = json.loads(await conn.read_message())
                if msg.get("method") in ("Runtime.consoleAPICalled", "Log.entryAdded", "Runtime.exceptionThrown"):
                    note(msg)
                if msg.get("id") == k:
                    return msg.get("result", {})

        def note(msg):
            p = msg["params"]
            if msg["method"] == "Log.entryAdded" and p["entry"]["level"] == "error":
                errors.append(p["entry"].get("text", "") + " " + p["entry"].get("url", ""))
            elif msg["method"] == "Runtime.consoleAPICalled" and p["type"] == "error":
                errors.append(" ".join(str(a.get("value", a.get("description", ""))) for a in p["args"]))
            elif msg["method"] == "Runtime.exceptionThrown":
                errors.append(p["exceptionDetails"].get("text", "exception"))

        await call("Runtime.enable")
        await call("Log.enable")
        await call("Emulation.setDeviceMetricsOverride", width=SIZE[0], height=SIZE[1], deviceScaleFactor=1,
                   mobile=False)
        await call("Page.navigate", url=url)
        t_end = time.monotonic() + wait
        while time.monotonic() < t_end:
            await call("Runtime.evaluate", expression="1")        # keeps the console's events coming in
            await __import__("asyncio").sleep(1.0)
        shot = await call("Page.captureScreenshot", format="png")
        conn.close()
        return base64.b64decode(shot["data"]), errors

    return IOLoop.current().run_sync(drive, timeout=wait + 120)


def rerun_shot(nc, png, wait=60.0):
    """Rerun's web viewer with the recording of ``nc``, after ``wait`` s; returns the console's
    errors."""
    import socket

    from viz.rerun_rec import record, serve_web

    # Chromium's helper processes may still write to its profile as the browser exits, so the
    # profile's folder is cleaned up as far as it can be rather than failing the shot
    with tempfile.TemporaryDirectory() as tmp, tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:
        rrd = record(nc, os.path.join(tmp, "cycle.rrd"))
        server, url = serve_web(rrd)
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        browser = subprocess.Popen([chromium(), *FLAGS, f"--user-data-dir={profile}",
                                    f"--window-size={SIZE[0]},{SIZE[1]}", f"--remote-debugging-port={port}",
                                    "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            for _ in range(100):
                try:
                    with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=2) as r:
                        pages = [t for t in json.load(r) if t.get("type") == "page"]
                    if pages:
                        break
                except OSError:
                    pass
                time.sleep(0.2)
            else:
                raise RuntimeError("headless chromium did not open its DevTools port")
            data, errors = _cdp(pages[0]["webSocketDebuggerUrl"], url, wait)      # serve_web's: WebGL, no examples
        finally:
            browser.terminate()
            server.terminate()
            for p in (browser, server):
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
    with open(png, "wb") as f:
        f.write(data)
    return errors


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", help="a run's results.nc (with output.fields on, the default)")
    ap.add_argument("--out", default=os.path.join("docs", "img"),
                    help="folder for meshcat-frame0.png, meshcat-frame10.png and rerun.png")
    ap.add_argument("--wait", type=float, default=60.0, help="seconds Rerun's viewer gets to load and draw")
    ap.add_argument("--only", choices=("meshcat", "rerun"), default=None)
    ap.add_argument("--strict", action="store_true", help="fail on any console error of Rerun's viewer")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    if a.only in (None, "meshcat"):
        for p in meshcat_shots(a.results, a.out):
            print(p)
    if a.only in (None, "rerun"):
        png = os.path.join(a.out, "rerun.png")
        errors = rerun_shot(a.results, png, a.wait)
        print(png)
        for e in errors:
            print(f"console error: {e}", file=sys.stderr)
        if errors and a.strict:
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
