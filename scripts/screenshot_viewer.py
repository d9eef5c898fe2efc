"""Screenshot of Rerun's web viewer showing a recording (for docs/images/).

Needs Debian's chromium and the `playwright` Python package (used only to drive
/usr/bin/chromium; no browser download):

    python3 -m venv /tmp/pw && /tmp/pw/bin/pip install playwright
    .venv/bin/rerun OUT/recording.rrd --web-viewer --web-viewer-port 9090 --renderer webgl &
    /tmp/pw/bin/python scripts/screenshot_viewer.py \
        "http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9876%2Fproxy&renderer=webgl" \
        docs/images/rerun_viewer.png 40

The last argument is how long to wait (s) for the viewer to load and draw (software
rendering is slow).
"""

import sys
import time

from playwright.sync_api import sync_playwright

ARGS = ["--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def main() -> None:
    url, out, wait = sys.argv[1], sys.argv[2], float(sys.argv[3])
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
        page = browser.new_page(viewport={"width": 1600, "height": 1000})
        page.goto(url)
        time.sleep(wait)
        page.screenshot(path=out)
        browser.close()


if __name__ == "__main__":
    main()
