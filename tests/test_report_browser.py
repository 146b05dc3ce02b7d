"""The HTML report in a real browser: headless Chromium (Debian's package) driven by Selenium.

The report of a real take with real gaps loads without a console error, its player advances
frames when played, clicking a gap on the timeline moves the time cursor to it and opens the
trajectory, and a screenshot of the player shows markers, not a blank canvas. A gap decided on
the page (a member's estimate, or no fill) and exported fills the take again through
``fill --decisions`` as chosen. A take whose
labels, file name, method names and notes are markup and script shows them all as text, and
none of it runs. Without a
browser the tests fail where ``MOCAPFILL_REQUIRE_BROWSER`` is set (``.ci/run`` sets it) and are
skipped elsewhere, saying why."""

from __future__ import annotations

import io
import json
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
    options.add_experimental_option("prefs", {"download.prompt_for_download": False,
                                              "download.directory_upgrade": True,
                                              "safebrowsing.enabled": True})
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


def download_into(driver, folder) -> None:
    """Let the page's downloads land in ``folder``, unasked (headless Chromium)."""
    folder.mkdir(parents=True, exist_ok=True)
    driver.execute_cdp_cmd("Browser.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(folder),
                                                           "eventsEnabled": False})


def downloaded(folder, name: str, timeout: float = 20.0):
    """The file ``name`` once the browser has written it whole into ``folder``."""
    path, deadline = folder / name, time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and not list(folder.glob("*.crdownload")) and path.stat().st_size > 0:
            return path
        time.sleep(0.1)
    raise AssertionError(f"no {name} downloaded into {folder} within {timeout} s: {sorted(folder.iterdir())}")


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


#: members whose estimate inside the default fill is their own ``--method`` fill of an interior gap
#: (tits runs on the long gaps only in the blend and fills all gaps jointly alone: its estimates differ)
SAME_ALONE = ("pca", "rigid", "kalman", "pattern", "spline")


def test_a_gap_decided_on_the_page_fills_the_take_so(browser, report, data, tmp_path, capsys):
    """Click a gap, choose a member; click another, leave it unfilled; export; fill again with
    --decisions: the first gap's samples are that member's own fill, the second is missing with
    its reason in the fill's notes, every other sample the default fill's."""
    from selenium.webdriver.common.by import By

    browser.get(report.as_uri())
    time.sleep(1.0)
    api = "return window.mocapfillReport"
    gap = browser.execute_script(f"{api}.longestGap(true)")
    assert browser.execute_script(f"{api}.decidable(arguments[0])", gap) == 2
    click_gap(browser, gap)
    assert browser.execute_script(f"{api}.selectedGap()") == gap
    assert browser.find_element(By.ID, "decide-panel").is_displayed()
    members = browser.execute_script(f"{api}.members(arguments[0])", gap)
    member = next(m for m in SAME_ALONE if m in members)
    rows = browser.find_elements(By.CSS_SELECTOR, "#decide-table tr")
    assert len(rows) >= len(members) + 3  # the header, the blend, every member that filled it whole, no fill
    element = browser.find_element(By.CSS_SELECTOR, f'input[data-choice="{member}"]')
    browser.execute_script("arguments[0].scrollIntoView({block: 'center'})", element)
    element.click()
    assert browser.execute_script(f"{api}.choice(arguments[0])", gap) == member
    assert f"decided: {member}" in browser.find_element(By.ID, "trajectory-title").text
    # the longest decidable gap of another marker, left unfilled
    other = browser.execute_script("""
        const api = window.mocapfillReport, mine = api.gap(arguments[0]).point;
        let best = -1, n = -1;
        for (let i = 0; i < api.gapCount(); i++) {
          const g = api.gap(i);
          if (g.point !== mine && api.decidable(i) === 2 && g.stop - g.start > n) { n = g.stop - g.start; best = i; }
        }
        return best;""", gap)
    assert other >= 0
    click_gap(browser, other)
    element = browser.find_element(By.CSS_SELECTOR, 'input[data-choice="unfilled"]')
    browser.execute_script("arguments[0].scrollIntoView({block: 'center'})", element)
    element.click()
    assert browser.execute_script(f"{api}.choice(arguments[0])", other) == "unfilled"
    # Export downloads the file: the one the browser wrote is the one applied
    folder = tmp_path / "downloads"
    download_into(browser, folder)
    export = browser.find_element(By.ID, "decisions-export")
    browser.execute_script("arguments[0].scrollIntoView({block: 'center'})", export)
    export.click()
    choices = downloaded(folder, "numediart_03_rolling.decisions.json")
    text = browser.execute_script("return document.getElementById('decisions-json').textContent")
    assert choices.read_text() == text  # the page shows what it downloaded
    assert "2 of " in browser.find_element(By.ID, "decisions-summary").text
    assert errors(browser) == []
    exported = json.loads(choices.read_text())
    assert [g["choice"] for g in exported["gaps"]] == ([member, "unfilled"] if gap < other else ["unfilled", member])
    assert exported["fill"]["edges"] == "leave" and exported["fill"]["network"] == "shipped"
    # the take filled again, honouring them; and the member's own fill
    take_path = data / "c3d/real-gaps/numediart_03_rolling.c3d"
    capsys.readouterr()
    assert main(["fill", str(take_path), "-o", str(tmp_path / "decided.c3d"), "--decisions", str(choices)]) == 0
    said = capsys.readouterr().out
    assert main(["fill", str(take_path), "-o", str(tmp_path / "member.c3d"), "--method", member, "-q"]) == 0
    take = read_motion(take_path)
    default, decided, alone = (read_motion(p).positions for p in
                               (report.parent / "filled.c3d", tmp_path / "decided.c3d", tmp_path / "member.c3d"))
    by = {g["choice"]: g for g in exported["gaps"]}

    def where(g):
        assert take.labels[g["point"]] == g["marker"]
        return slice(g["first"] - take.first_frame, g["last"] - take.first_frame + 1), g["point"]

    frames, p = where(by[member])
    assert take.missing[frames, p].all() and np.isfinite(decided[frames, p]).all()
    assert np.array_equal(decided[frames, p], alone[frames, p])  # the member's own fill, to the bit
    assert not np.array_equal(decided[frames, p], default[frames, p])
    frames_u, p_u = where(by["unfilled"])
    assert np.isnan(decided[frames_u, p_u]).all() and np.isfinite(default[frames_u, p_u]).all()
    rest = np.ones(take.missing.shape, bool)
    rest[frames, p] = rest[frames_u, p_u] = False
    assert np.array_equal(decided[rest], default[rest], equal_nan=True)  # every other sample the default's
    g = by["unfilled"]
    assert f"{g['marker']}: frames {g['first']}-{g['last']} " in said
    assert "left by decision (numediart_03_rolling.decisions.json)" in said
    assert "decisions: numediart_03_rolling.decisions.json: 2 gaps decided, 2 changed from the blend" in said


def test_several_gaps_are_decided_at_once(browser, report):
    """The bulk choices: a marker's gaps, the gaps longer than a length; a member only where it
    filled the gap whole; clear forgets them all."""
    from selenium.webdriver.common.by import By

    browser.get(report.as_uri())
    time.sleep(1.0)
    api = "return window.mocapfillReport"
    n = browser.execute_script(f"{api}.gapCount()")
    gaps = [browser.execute_script(f"{api}.gap(arguments[0])", i) for i in range(n)]
    decidable = [browser.execute_script(f"{api}.decidable(arguments[0])", i) for i in range(n)]
    gap = browser.execute_script(f"{api}.longestGap(true)")
    click_gap(browser, gap)
    element = browser.find_element(By.CSS_SELECTOR, 'input[data-choice="unfilled"]')
    browser.execute_script("arguments[0].scrollIntoView({block: 'center'})", element)
    element.click()
    browser.find_element(By.ID, "decide-marker").click()
    mine = [i for i in range(n) if gaps[i]["point"] == gaps[gap]["point"] and decidable[i]]
    chosen = [i for i in range(n) if browser.execute_script(f"{api}.choice(arguments[0])", i) != "blend"]
    assert chosen == mine and len(mine) >= 1
    # every gap longer than 100 frames: the member where it filled them whole, the others skipped
    member = browser.execute_script(f"{api}.members(arguments[0])", gap)[0]
    browser.execute_script(f"{api}.choose(arguments[0], arguments[1])", gap, member)
    browser.find_element(By.ID, "decisions-clear").click()
    assert browser.execute_script(f"{api}.choice(arguments[0])", gap) == "blend"
    browser.execute_script(f"{api}.choose(arguments[0], arguments[1])", gap, member)
    length = browser.find_element(By.ID, "decide-length")
    length.clear()
    length.send_keys("100")
    browser.find_element(By.ID, "decide-longer").click()
    long_ones = [i for i in range(n) if decidable[i] and gaps[i]["stop"] - gaps[i]["start"] > 100]
    took = [i for i in long_ones if browser.execute_script(f"{api}.choice(arguments[0])", i) == member]
    assert gap in took and set(took) == {i for i in long_ones
                                         if member in browser.execute_script(f"{api}.members(arguments[0])", i)}
    assert all(browser.execute_script(f"{api}.choice(arguments[0])", i) == "blend" for i in range(n)
               if i not in took)
    note = browser.find_element(By.ID, "decide-note").text
    assert note.startswith(f"{member}: {len(took)} gaps")
    exported = json.loads(browser.execute_script(f"{api}.decisions()"))
    assert len(exported["gaps"]) == len(took) and {g["choice"] for g in exported["gaps"]} == {member}
    assert errors(browser) == []


def test_a_report_from_files_has_no_decisions(browser, data, report, tmp_path):
    """mocapfill report ORIGINAL FILLED has no members' estimates: no decision panel."""
    from selenium.webdriver.common.by import By

    page = tmp_path / "plain.html"
    assert main(["report", str(data / "c3d/real-gaps/numediart_03_rolling.c3d"), str(report.parent / "filled.c3d"),
                 "-o", str(page)]) == 0
    browser.get(page.as_uri())
    time.sleep(1.0)
    gap = browser.execute_script("return window.mocapfillReport.longestGap(true)")
    click_gap(browser, gap)
    assert browser.find_element(By.ID, "trajectory-panel").is_displayed()
    assert not browser.find_element(By.ID, "decide-panel").is_displayed()
    assert not browser.find_element(By.ID, "decisions-panel").is_displayed()
    assert errors(browser) == []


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
