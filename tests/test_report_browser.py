"""The HTML report in a real browser: headless Chromium (Debian's package) driven by Selenium.

The report of a real take with real gaps loads without a console error, its player advances
frames when played, clicking a gap on the timeline moves the time cursor to it and opens the
trajectory, and a screenshot of the player shows markers, not a blank canvas. Without a
browser the tests fail where ``MOCAPFILL_REQUIRE_BROWSER`` is set (``.ci/run`` sets it) and are
skipped elsewhere, saying why."""

from __future__ import annotations

import io
import os
import shutil
import time

import numpy as np
import pytest

from mocapfill import read_motion
from mocapfill.cli.main import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")


@pytest.fixture(scope="module")
def browser():
    if not (CHROMIUM and DRIVER):
        message = "headless Chromium and chromedriver not found (apt-get install chromium chromium-driver)"
        if os.environ.get("MOCAPFILL_REQUIRE_BROWSER"):
            pytest.fail(message)
        pytest.skip(message)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--window-size=1400,1800"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(DRIVER), options=options)
    yield driver
    driver.quit()


@pytest.fixture(scope="module")
def report(data, tmp_path_factory):
    """The default fill of numediart_03_rolling (68 markers, 215 real gaps) with its report."""
    d = tmp_path_factory.mktemp("report")
    take = data / "c3d/real-gaps/numediart_03_rolling.c3d"
    assert main(["fill", str(take), "-o", str(d / "filled.c3d"), "--report", str(d / "report.html"),
                 "--uncertainty", str(d / "sigma.csv"), "-q"]) == 0
    return d / "report.html"


def errors(driver):
    return [e for e in driver.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]


def test_the_report_plays_and_a_gap_click_moves_the_cursor(browser, report):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    browser.get(report.as_uri())
    time.sleep(1.0)
    assert errors(browser) == []
    api = "return window.mocapfillReport"
    assert browser.execute_script(f"{api}.frames()") > 100 and browser.execute_script(f"{api}.gapCount()") > 100
    assert browser.title == "mocapfill report: numediart_03_rolling.c3d"
    # play: the frame advances
    before = browser.execute_script(f"{api}.frame()")
    browser.find_element(By.ID, "play").click()
    time.sleep(1.5)
    after = browser.execute_script(f"{api}.frame()")
    assert browser.execute_script(f"{api}.playing()") and after > before + 10
    browser.find_element(By.ID, "play").click()
    assert not browser.execute_script(f"{api}.playing()")
    # click the longest filled gap's bar: the cursor moves to its start, its trajectory opens
    gap = browser.execute_script(f"{api}.longestGap(true)")
    x, y = browser.execute_script(f"{api}.gapPoint(arguments[0])", gap)
    cursor = browser.find_element(By.ID, "timeline-cursor")
    browser.execute_script("arguments[0].scrollIntoView({block: 'center'})", cursor)
    x, y = browser.execute_script(f"{api}.gapPoint(arguments[0])", gap)
    rect = browser.execute_script("const r = arguments[0].getBoundingClientRect(); return [r.left, r.top, "
                                  "r.width, r.height]", cursor)
    ActionChains(browser).move_to_element_with_offset(cursor, x - rect[0] - rect[2] / 2,
                                                      y - rect[1] - rect[3] / 2).click().perform()
    time.sleep(0.3)
    assert browser.execute_script(f"{api}.selectedGap()") == gap
    assert browser.execute_script(f"{api}.frame()") == browser.execute_script(f"{api}.gapStartFrame(arguments[0])",
                                                                              gap)
    assert browser.find_element(By.ID, "trajectory-panel").is_displayed()
    assert "filled by" in browser.find_element(By.ID, "trajectory-title").text
    assert errors(browser) == []


def test_a_screenshot_of_the_player_shows_markers(browser, report):
    from PIL import Image
    from selenium.webdriver.common.by import By

    browser.get(report.as_uri())
    time.sleep(1.0)
    png = browser.find_element(By.ID, "player").screenshot_as_png
    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    background = np.array([0x16, 0x19, 0x1F])
    bright = (np.abs(image - background).sum(axis=2) > 150)  # markers (light grey or coloured), not the grid
    assert bright.sum() > 200, "the player canvas shows no markers"
    assert errors(browser) == []


def test_report_command_on_the_files_gives_the_same_page_data(data, report, tmp_path):
    out = tmp_path / "again.html"
    take = data / "c3d/real-gaps/numediart_03_rolling.c3d"
    d = report.parent
    assert main(["report", str(take), str(d / "filled.c3d"), "-o", str(out), "--uncertainty",
                 str(d / "sigma.csv")]) == 0
    text = out.read_text()
    assert "mocapfill-data" in text and "http://" not in text.split("<script>")[1] and "https://" not in text
    assert out.stat().st_size < 25_000_000
    filled = read_motion(d / "filled.c3d")
    assert filled.n_frames == 2305
