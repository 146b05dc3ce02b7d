"""The HTML report in a real browser: headless Chromium (Debian's package) driven by Selenium.

The report of a real take with real gaps loads without a console error, its player advances
frames when played, clicking a gap on the timeline moves the time cursor to it and opens the
trajectory, and a screenshot of the player shows markers, not a blank canvas. A take whose
labels, file name, method names and notes are markup and script shows them all as text, and
none of it runs. Without a
browser the tests fail where ``MOCAPFILL_REQUIRE_BROWSER`` is set (``.ci/run`` sets it) and are
skipped elsewhere, saying why."""

from __future__ import annotations

import io
import os
import shutil
import time

import dataclasses

import numpy as np
import pytest

from mocapfill import read_motion
from mocapfill.cli.main import main
from mocapfill.corruption import apply_mask
from mocapfill.methods import get_method
from mocapfill.io import write_motion
from mocapfill.report import ReportInput, write_report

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


def click_gap(driver, gap: int) -> None:
    """Click the middle of gap ``gap``'s bar on the timeline, as a user does."""
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    cursor = driver.find_element(By.ID, "timeline-cursor")
    driver.execute_script("arguments[0].scrollIntoView({block: 'center'})", cursor)
    x, y = driver.execute_script("return window.mocapfillReport.gapPoint(arguments[0])", gap)
    rect = driver.execute_script("const r = arguments[0].getBoundingClientRect(); return [r.left, r.top, "
                                 "r.width, r.height]", cursor)
    ActionChains(driver).move_to_element_with_offset(cursor, x - rect[0] - rect[2] / 2,
                                                     y - rect[1] - rect[3] / 2).click().perform()
    time.sleep(0.3)


def test_the_report_plays_and_a_gap_click_moves_the_cursor(browser, report):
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
    click_gap(browser, gap)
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


#: strings that are markup or script, each of which would run or break the page if any of it
#: were read as HTML (or, the last two, as a line end or an entity)
HOSTILE = ("<!--<script>", "</script><script>window.__pwned=1</script>", '<img src=x onerror="window.__pwned=1">',
           "\"'><svg onload=window.__pwned=1>", "LINE\u2028SEP", "a&amp;b")
#: a take's file name as hostile (no '/' in a file name): the page's title
HOSTILE_NAME = "\"'><img src=x onerror=window.__pwned=1>.c3d"


def hostile_take(data, path):
    """400 frames of a real take, its first markers relabelled HOSTILE, each with a gap, written
    to ``path`` (C3D keeps every one of these labels as it is)."""
    take = read_motion(data / "c3d/cmu41/02_01.c3d").frames(0, 400)
    labels = HOSTILE + take.labels[len(HOSTILE):]
    mask = np.zeros(take.missing.shape, bool)
    for k in range(len(HOSTILE)):
        mask[100 + 10 * k:130 + 10 * k, k] = True
    take = dataclasses.replace(take, labels=labels).with_positions(apply_mask(take.positions, mask))
    write_motion(take, path)
    assert read_motion(path).labels[:len(HOSTILE)] == HOSTILE
    return path


def check_page_is_text(driver, page, wanted: tuple[str, ...], title: str, labels: tuple[str, ...]) -> None:
    """Load ``page``: nothing of the data ran or became an element, the page works (no console
    error, gaps clickable), ``wanted`` shows as text in the summary and the legend, the title is
    ``title`` and the trajectory titles of the gaps name ``labels``."""
    from selenium.webdriver.common.by import By

    driver.get(page.as_uri())
    time.sleep(1.0)
    assert errors(driver) == []
    assert driver.execute_script("return window.__pwned") is None
    assert driver.execute_script("return typeof window.mocapfillReport") == "object"
    assert driver.execute_script("return document.querySelectorAll('img, svg, iframe, object').length") == 0
    assert driver.execute_script("return document.scripts.length") == 2  # the data and the player's own
    assert driver.title == title
    shown = driver.execute_script("return document.getElementById('summary').textContent + '\\n' + "
                                  "document.getElementById('legend').textContent")
    for text in wanted:
        assert text in shown
    assert title in driver.find_element(By.TAG_NAME, "h1").get_attribute("textContent")
    api = "return window.mocapfillReport"
    gap = driver.execute_script(f"{api}.longestGap()")
    click_gap(driver, gap)
    assert driver.execute_script(f"{api}.selectedGap()") == gap
    assert driver.find_element(By.ID, "trajectory-panel").is_displayed()
    titles = [driver.execute_script("window.mocapfillReport.select(arguments[0]); "
                                    "return document.getElementById('trajectory-title').textContent", i)
              for i in range(driver.execute_script(f"{api}.gapCount()"))]
    for label in labels:
        assert any(t.startswith(f"{label}: frames ") for t in titles), label
    time.sleep(0.3)  # a few frames drawn with the hostile labels on the canvases
    assert errors(driver) == [] and driver.execute_script("return window.__pwned") is None


def test_hostile_labels_and_file_name_through_fill_are_text(browser, data, tmp_path):
    take = hostile_take(data, tmp_path / HOSTILE_NAME)
    page = tmp_path / "report.html"
    assert main(["fill", str(take), "-o", str(tmp_path / "filled.c3d"), "--report", str(page),
                 "--uncertainty", str(tmp_path / "sigma.csv"), "-q"]) == 0
    # the network's note names the markers it does not know: the first label, in the summary
    check_page_is_text(browser, page, ("does not know: <!--<script",), f"mocapfill report: {HOSTILE_NAME}", HOSTILE)
    # mocapfill report, from the files, with the σ file
    again = tmp_path / "again.html"
    assert main(["report", str(take), str(tmp_path / "filled.c3d"), "-o", str(again),
                 "--uncertainty", str(tmp_path / "sigma.csv")]) == 0
    check_page_is_text(browser, again, (), "mocapfill report: filled.c3d", HOSTILE)


def test_hostile_method_names_notes_and_reasons_are_text(browser, data, tmp_path):
    """Everything else a report shows that a file could have said (a σ file's method column, a
    fill's notes and reasons, a title), hostile, through the public ReportInput."""
    take = read_motion(hostile_take(data, tmp_path / "take.c3d"))
    result = get_method("spline").fit_transform(take)
    pos = result.motion.positions.copy()
    pos[100:130, 0] = np.nan  # the first marker's gap left, with a hostile reason
    filled = result.motion.with_positions(pos)
    source = np.where(take.missing & ~filled.missing, np.arange(take.n_points)[None, :] % 2, -1).astype(np.int8)
    methods = (HOSTILE[1], HOSTILE[2])
    page = write_report(ReportInput(take, filled, HOSTILE[3], None, source, methods, ((0, 100, 130, HOSTILE[0]),),
                                    (HOSTILE[4], HOSTILE[5]), {HOSTILE[1]: 0.6, HOSTILE[2]: 0.4}, HOSTILE[2]),
                        tmp_path / "report.html")
    check_page_is_text(browser, page, (f"{HOSTILE[3]}: {HOSTILE[1]} 60 %", f"{HOSTILE[2]} 40 %", HOSTILE[0],
                                       HOSTILE[4], HOSTILE[5]), f"mocapfill report: {HOSTILE[2]}", HOSTILE)
    # the legend names each method, then "left"
    legend = browser.execute_script("return document.getElementById('legend').textContent")
    assert legend == f"{HOSTILE[1]} \u00a0 {HOSTILE[2]} \u00a0 left"
