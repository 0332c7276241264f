"""Open an HTML page in a real headless Chromium (Playwright driving Debian's ``chromium``) and say what a
person would see: console errors, images that did not decode, horizontal overflow, where an element is.

Used by tests/test_report_browser.py.  ``CHROMIUM`` (default ``/usr/bin/chromium``, else ``chromium`` on
the PATH) names the browser; ``.ci/run`` installs Debian's package when it is missing.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field


def chromium_path() -> str | None:
    """The Chromium executable, or None."""
    env = os.environ.get("CHROMIUM")
    if env:
        return env if os.path.exists(env) else shutil.which(env)
    for name in ("/usr/bin/chromium", "chromium", "chromium-browser"):
        p = name if os.path.isabs(name) and os.path.exists(name) else shutil.which(name)
        if p:
            return p
    return None


@dataclass
class PageView:
    """What one viewport showed."""

    width: int
    console_errors: list[str] = field(default_factory=list)
    page_errors: list[str] = field(default_factory=list)
    failed_requests: list[str] = field(default_factory=list)
    images: list[dict] = field(default_factory=list)
    scroll_width: int = 0
    client_width: int = 0
    rects: dict[str, dict | None] = field(default_factory=dict)
    screenshot: str | None = None

    @property
    def broken_images(self) -> list[str]:
        """Images that did not load or decode (no natural size)."""
        return [i["src"][:80] for i in self.images if not (i["complete"] and i["naturalWidth"] > 0)]

    @property
    def overflows(self) -> bool:
        """The page is wider than the viewport (a horizontal scroll bar on the whole page)."""
        return self.scroll_width > self.client_width + 1


_PROBE = """(selectors) => {
  const imgs = Array.from(document.images).map(i => ({src: i.currentSrc || i.src, complete: i.complete,
      naturalWidth: i.naturalWidth, naturalHeight: i.naturalHeight, decoded: i.complete && i.naturalWidth > 0}));
  const rects = {};
  for (const s of selectors) {
    const e = document.querySelector(s);
    if (!e) { rects[s] = null; continue; }
    const r = e.getBoundingClientRect();
    rects[s] = {top: r.top, bottom: r.bottom, left: r.left, right: r.right, width: r.width, height: r.height};
  }
  return {images: imgs, scrollWidth: document.documentElement.scrollWidth,
          clientWidth: document.documentElement.clientWidth, rects: rects};
}"""


def view_page(path: str, widths: tuple[int, ...] = (1400, 400), *, height: int = 900, selectors: tuple[str, ...] = (),
              screenshot_dir: str | None = None, timeout_ms: int = 60_000) -> list[PageView]:
    """Open ``path`` at each width (and ``height`` px); return what each showed.

    Every image is awaited (``img.decode()``) before the probe; with ``screenshot_dir`` a full-page
    screenshot ``<stem>_<width>.png`` is written there for a person to look at.
    """
    from playwright.sync_api import sync_playwright

    exe = chromium_path()
    if exe is None:
        raise RuntimeError("no Chromium: install Debian's chromium (apt-get install -y chromium) or set CHROMIUM")
    url = "file://" + os.path.abspath(path)
    out = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=["--no-sandbox", "--disable-gpu"])
        try:
            for w in widths:
                view = PageView(width=w)
                page = browser.new_page(viewport={"width": w, "height": height})
                page.on("console", lambda m, v=view: v.console_errors.append(m.text) if m.type == "error" else None)
                page.on("pageerror", lambda e, v=view: v.page_errors.append(str(e)))
                page.on("requestfailed", lambda r, v=view: v.failed_requests.append(r.url[:120]))
                page.goto(url, wait_until="load", timeout=timeout_ms)
                page.evaluate("() => Promise.all(Array.from(document.images).map(i => i.decode().catch(() => null)))")
                probe = page.evaluate(_PROBE, list(selectors))
                view.images = probe["images"]
                view.scroll_width, view.client_width = probe["scrollWidth"], probe["clientWidth"]
                view.rects = probe["rects"]
                if screenshot_dir is not None:
                    os.makedirs(screenshot_dir, exist_ok=True)
                    stem = os.path.splitext(os.path.basename(path))[0]
                    view.screenshot = os.path.join(screenshot_dir, f"{stem}_{w}.png")
                    page.screenshot(path=view.screenshot, full_page=True)
                page.close()
                out.append(view)
        finally:
            browser.close()
    return out
