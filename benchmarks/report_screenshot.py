"""The README's screenshot of a report: the default fill of the shipped sample with the demo's
gaps, its report opened in headless Chromium (Debian's package) with one long gap clicked.

    .venv/bin/python -m benchmarks.report_screenshot [-o docs/report.png]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

from mocapfill import read_motion, sample_path
from mocapfill.cli.demo import demo_gaps
from mocapfill.methods import get_method
from mocapfill.report import report_input, write_report

from .harness import DOCS


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", type=Path, default=DOCS / "report.png")
    args = ap.parse_args()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    truth = read_motion(sample_path())
    take, _, _ = demo_gaps(truth)
    result = get_method("auto").fit_transform(take)
    with tempfile.TemporaryDirectory() as tmp:
        page = Path(tmp) / "report.html"
        write_report(report_input(take, result, "sample_jumpturn.c3d (the demo's gaps)"), page)
        options = webdriver.ChromeOptions()
        options.binary_location = shutil.which("chromium")
        for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1400,1500",
                     "--hide-scrollbars"):
            options.add_argument(flag)
        driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
        try:
            driver.get(page.as_uri())
            time.sleep(1.0)
            gap = driver.execute_script("return window.mocapfillReport.longestGap(true)")
            driver.execute_script("window.mocapfillReport.select(arguments[0])", gap)
            driver.execute_script("window.mocapfillReport.setFrame(window.mocapfillReport.gapStartFrame("
                                  "arguments[0]) + 40)", gap)
            time.sleep(0.5)
            height = driver.execute_script("return document.body.scrollHeight")
            driver.set_window_size(1400, height + 400)
            time.sleep(0.5)
            driver.save_screenshot(str(args.output))
        finally:
            driver.quit()
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
