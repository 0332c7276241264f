"""The sentry report opened in a real headless Chromium (tests/browser.py) at a desktop and a phone width.

Builds a small report with the real command (walking, three controllers, the animation) and a quick
robustness report, opens each at 1400 px and 400 px and checks what a person would see: no console or
page errors, every image (and the animation) decoded, no page-wide horizontal scroll at 400 px, no
table wider than the desktop body, the summary's top inside the first screen at 1400 px.  Full-page
screenshots go to build/screenshots/ (gitignored) for a person to look at; their path is printed.
Skipped only when no Chromium is installed (``.ci/run`` installs Debian's package).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re

import pytest
from browser import chromium_path, view_page

from parawrist.cli import main

pytest.importorskip("playwright.sync_api", reason="playwright is in the test extra (pip install -e .[test])")
if chromium_path() is None:
    pytest.skip("no Chromium: apt-get install -y chromium (or set CHROMIUM)", allow_module_level=True)

SCREENSHOTS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "build", "screenshots")
WIDTHS = (1400, 400)
HEIGHT = 900
_GIF = re.compile(r'<img[^>]*src="data:image/gif;base64,')


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([*argv, "--json"])
    assert code == 0, err.getvalue()
    return json.loads(out.getvalue())


@pytest.fixture(scope="module")
def sentry_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("browser") / "sentry"
    res = _run(["sentry", "--out", str(out), "--variants", "walking", "--controllers", "pid", "fuzzy_smc",
                "kinematic", "--animate"])
    return str(out / "report.html"), res


@pytest.fixture(scope="module")
def robustness_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("browser") / "robustness"
    _run(["sentry", "--study", "robustness", "--quick", "--controllers", "pid", "fuzzy_smc", "--out", str(out)])
    return str(out / "report.html")


def _copy_as(path, name):
    """The report under a stable name (the screenshots are named after it)."""
    os.makedirs(SCREENSHOTS, exist_ok=True)
    dst = os.path.join(SCREENSHOTS, name)
    with open(path, "rb") as fi, open(dst, "wb") as fo:
        fo.write(fi.read())
    return dst


def _check_views(views, *, n_images):
    for v in views:
        where = f"at {v.width} px"
        assert v.console_errors == [], where
        assert v.page_errors == [], where
        assert v.failed_requests == [], where
        assert len(v.images) == n_images, where
        assert v.broken_images == [], where
        assert all(i["naturalWidth"] > 100 and i["naturalHeight"] > 100 for i in v.images), where
        assert not v.overflows, f"{where}: the page is {v.scroll_width} px wide in a {v.client_width} px viewport"
        body = v.rects["body"]
        for sel, r in v.rects.items():
            if sel.startswith(".tw") and r is not None:  # a table's box never sticks out of the body
                assert r["right"] <= body["right"] + 1, f"{where}: {sel} overflows the body"
        print(f"screenshot ({v.width} px): {v.screenshot}")


def test_sentry_report_in_a_browser(sentry_report):
    path, res = sentry_report
    page = open(path, encoding="utf-8").read()
    assert len(page) < 5e6, "the report stays small"
    assert len(_GIF.findall(page)) == 1  # the animation, inline
    assert res["animation"]["controller"] in ("pid", "fuzzy_smc", "kinematic")
    n_images = page.count("<img ")
    assert n_images == sum(f.endswith((".png", ".gif")) for f in res["files"])
    views = view_page(_copy_as(path, "sentry_report.html"), WIDTHS, height=HEIGHT, screenshot_dir=SCREENSHOTS,
                      selectors=("body", "#summary", "#animation", ".tw", "#metrics-pointing table",
                                 "#metrics-effort table", "#summary table"))
    _check_views(views, n_images=n_images)
    desk = views[0]
    for sel in ("#metrics-pointing table", "#metrics-effort table", "#summary table"):
        r = desk.rects[sel]  # the tables fit the desktop body (no scrolling needed at 1400 px)
        assert r is not None and r["right"] <= desk.rects["body"]["right"] + 1, sel
    s = desk.rects["#summary"]
    assert s is not None and 0 <= s["top"] < HEIGHT, "the summary starts within the first screen at 1400 px"
    assert s["bottom"] - s["top"] > 100  # and holds the paragraph and its table
    gif = [i for i in desk.images if i["src"].startswith("data:image/gif")]
    assert len(gif) == 1 and gif[0]["naturalWidth"] >= 600


def test_robustness_report_in_a_browser(robustness_report):
    page = open(robustness_report, encoding="utf-8").read()
    n_images = page.count("<img ")
    views = view_page(_copy_as(robustness_report, "robustness_report.html"), WIDTHS, height=HEIGHT,
                      screenshot_dir=SCREENSHOTS, selectors=("body", ".tw"))
    _check_views(views, n_images=n_images)
    assert n_images >= 1
