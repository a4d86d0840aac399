"""The README's screenshots of the views, made the way a user opens them: the Meshcat page
(`taichi-lube view --html`) in Debian's headless Chromium, at the frame of the cycle's peak
film pressure and 100 deg later.

    python examples/screenshots.py RESULTS.nc [--out docs/img]
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile

CHROMIUM_FLAGS = ["--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                  "--disable-background-networking", "--disable-component-update", "--no-first-run",
                  "--window-size=1000,700", "--virtual-time-budget=4000"]


def meshcat_page(results, out_dir, frames=(0, 10)):
    """Write meshcat-frame<N>.png for each frame of ``frames``; return their paths."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("screenshots: Debian's chromium is needed (apt-get install chromium)")
    os.makedirs(out_dir, exist_ok=True)
    html = os.path.join(tempfile.mkdtemp(), "cycle.html")
    subprocess.run([sys.executable, "-m", "taichi_lube.cli", "view", results, "--html", html], check=True,
                   stdout=subprocess.DEVNULL)
    paths = []
    for n in frames:
        png = os.path.join(out_dir, f"meshcat-frame{n}.png")
        subprocess.run([chromium, *CHROMIUM_FLAGS, f"--user-data-dir={tempfile.mkdtemp()}", f"--screenshot={png}",
                        f"file://{html}#frame={n}"], check=True, capture_output=True, timeout=120)
        paths.append(png)
    return paths


if __name__ == "__main__":
    out = sys.argv[sys.argv.index("--out") + 1] if "--out" in sys.argv else os.path.join("docs", "img")
    for p in meshcat_page(sys.argv[1], out):
        print(p)
