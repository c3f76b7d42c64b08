"""The quick report, opened in a real browser: every image loads, every lesson has its section,
the console stays clean, and no stability row says "not caught"."""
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


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    done = run_cli("report", "--quick", "--out", out, timeout=1800)
    assert done.returncode == 0, done.stderr
    return out


def test_the_quick_report_loads_in_a_real_browser(report):
    browser = _browser()
    try:
        browser.get("file://" + os.path.join(str(report), "index.html"))
        images = browser.execute_script(
            "return Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, i.naturalWidth,"
            " i.getAttribute('alt'), i.getAttribute('width'), i.getAttribute('height')])")
        assert len(images) >= 2 * len(sandbox.lessons())
        for src, complete, width, alt, w, h in images:
            assert complete and width > 0, f"{src} did not load"
            assert alt and w and h, f"{src} lacks alt text or a size"
        sections = browser.execute_script("return Array.from(document.querySelectorAll('section')).map(s => s.id)")
        assert sorted(sections) == sandbox.lessons()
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
    assert "| stopped |" in md and "| stable |" in md


def test_every_study_and_bench_ran(report):
    """The report survives a study or bench that fails (it lists the error); here none may."""
    md = (report / "index.md").read_text()
    for failed in ("study failed:", "bench failed:", "core bench failed:"):
        assert failed not in md
    sections = {part.split("\n", 1)[0]: part for part in md.split("\n## ")[1:]}
    assert "| canvas frame |" in sections["The sandbox's own figures"]
    for lesson in sandbox.lessons():
        if os.path.exists(os.path.join(REPO, "lessons", lesson, "bench.py")):
            assert "### Benchmark" in sections[lesson], lesson
