"""The quick report, opened in a real browser: every image loads, the lesson has its section, the
console stays clean, and no stability row says "not caught".

The report is built for one lesson that has a bench, pregenerated: every part of a section (GIFs,
study, hard cases, bench) and the sandbox's own figures come from the same code for every lesson,
and the other lessons' parts are each tested where they are cheaper: each LAB's
``sandbox study LESSON --quick`` runs as written (test_labs), each lesson's hard cases are judged by
its own tests, and test_dependencies checks that every bench's imports are installed."""
import os
import shutil

import pytest

import sandbox
from helpers import REPO, run_cli


def _browser():
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    if not chromium or not driver:
        pytest.skip("needs Debian's chromium and chromium-driver (installed by .ci/run)")
    try:
        from selenium import webdriver
    except ImportError:
        pytest.skip("needs selenium (pip install -e '.[dev]')")
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--allow-file-access-from-files"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=webdriver.ChromeService(executable_path=driver), options=options)


LESSON = "pregenerated"
pytestmark = pytest.mark.xdist_group("report")  # one worker builds the report once


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    done = run_cli("report", "--quick", "--lesson", LESSON, "--out", out, timeout=1800)
    assert done.returncode == 0, done.stderr
    return out


def test_the_quick_report_loads_in_a_real_browser(report):
    browser = _browser()
    try:
        browser.get("file://" + os.path.join(str(report), "index.html"))
        images = browser.execute_script(
            "return Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, i.naturalWidth,"
            " i.getAttribute('alt'), i.getAttribute('width'), i.getAttribute('height')])")
        assert len(images) >= len(sandbox.scene_class(LESSON).PRESETS) + 1  # the GIFs and the study plot
        for src, complete, width, alt, w, h in images:
            assert complete and width > 0, f"{src} did not load"
            assert alt and w and h, f"{src} lacks alt text or a size"
        sections = browser.execute_script("return Array.from(document.querySelectorAll('section')).map(s => s.id)")
        assert sections == [LESSON]
        errors = [entry for entry in browser.get_log("browser") if entry["level"] in ("SEVERE", "ERROR")]
        assert errors == []
    finally:
        browser.quit()


def test_the_page_asks_nothing_of_the_network(report):
    text = (report / "index.html").read_text()
    for marker in ("http://", "https://", "<script", "@import", "<link"):
        assert marker not in text


def test_no_hard_case_is_left_uncaught(report):
    md = (report / "index.md").read_text()
    assert "| not caught |" not in md
    rows = md.split("### Stability", 1)[1].split("\n\n", 2)[1].splitlines()[2:]
    cells = [row.split(" | ") for row in rows]
    assert cells and all(c[3] == c[2] for c in cells), rows  # each outcome as theory predicts


def test_every_study_and_bench_ran(report):
    """The report survives a study or bench that fails (it lists the error); here none may."""
    md = (report / "index.md").read_text()
    for failed in ("study failed:", "bench failed:", "core bench failed:"):
        assert failed not in md
    sections = {part.split("\n", 1)[0]: part for part in md.split("\n## ")[1:]}
    assert "| canvas frame |" in sections["The sandbox's own figures"]
    assert os.path.exists(os.path.join(REPO, "lessons", LESSON, "bench.py"))
    assert "### Benchmark" in sections[LESSON]
    assert "### " in sections[LESSON].split("### Stability")[0], "the study's table"
