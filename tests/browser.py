"""A real browser for the tests: Debian's headless Chromium, driven through selenium.

``page(url)`` loads a page, waits for rerun's web viewer to draw the recording, and returns
a screenshot, the browser's console log and every address the page asked for. Without
Chromium, its driver or selenium the tests that need them are skipped with the command that
installs them, except in CI (``CI=true``), where a missing browser is a failure: CI's run
installs it (``.ci/run``).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

INSTALL = ("install Chromium and its driver (Debian or Ubuntu: sudo apt-get install chromium chromium-driver); "
           "selenium comes with ./scripts/setup")
# the warning badge rerun's views show on a problem ("Unknown timeline", ...), in its light theme
BADGE_RGB = (252, 242, 230)
# console messages of the viewer that say nothing of the recording: the browser here renders in
# software, and the web backend does without some window commands
VIEWER_WARNING = re.compile(r'\d+:\d+ "\s*(WARN|ERROR) ')  # the viewer's log lines: "LEVEL module: text"
HARMLESS = re.compile(r"Software rasterizer|Unhandled egui viewport command|deprecated parameters for the "
                      r"initialization|values for \\?\"(notebook|persist)\\?\" query|No available adapters")


def _missing(what: str) -> None:
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"{what} is missing: CI's run must install it (.ci/run); {INSTALL}")
    pytest.skip(f"{what} is missing: {INSTALL}")


def chromium() -> tuple[str, str]:
    """The paths of Chromium and its driver, or a skip (a failure in CI)."""
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    if browser is None:
        _missing("Chromium")
    if driver is None:
        _missing("chromedriver (Debian's chromium-driver)")
    try:
        import selenium  # noqa: F401
    except ImportError:
        _missing("selenium")
    return browser, driver


@dataclass
class Page:
    image: np.ndarray  # the screenshot, RGB
    console: list[dict]  # the browser's console log: level, message
    requested: list[str]  # every URL the page asked for

    def problems(self) -> list[str]:
        """The console's errors and the viewer's warnings, but the HARMLESS ones."""
        return [entry["message"] for entry in self.console
                if (entry["level"] == "SEVERE" or VIEWER_WARNING.search(entry["message"]))
                and not HARMLESS.search(entry["message"])]

    def badges(self) -> int:
        """How many warning badges the views show (regions of BADGE_RGB as large as one)."""
        import cv2

        mask = (np.abs(self.image.astype(int) - BADGE_RGB).sum(axis=2) <= 6).astype(np.uint8)
        count, _, stats, _ = cv2.connectedComponentsWithStats(mask)
        return sum(1 for s in stats[1:] if s[cv2.CC_STAT_AREA] > 500)

    def pixels(self, rgb: tuple[int, int, int], tolerance: int = 12) -> int:
        return int((np.abs(self.image.astype(int) - rgb).max(axis=2) <= tolerance).sum())

    def outside(self) -> list[str]:
        """The addresses the page asked for that are not on this machine."""
        return [url for url in self.requested
                if not url.startswith(("http://127.0.0.1:", "data:", "blob:")) and url != "about:blank"]


def page(url: str, ready: Callable[[np.ndarray], bool] = lambda image: True, seconds: float = 40.0,
         size: tuple[int, int] = (1600, 1000)) -> Page:
    """Load ``url`` in headless Chromium (every host name but 127.0.0.1 unresolvable, so a
    request to the internet fails and shows), take screenshots until two in a row are
    ``ready`` (the viewer has drawn the recording) or ``seconds`` pass, then read the last
    screenshot and the logs."""
    browser, driver_path = chromium()
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    import cv2

    options = Options()
    options.binary_location = browser
    for argument in ("--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                     f"--window-size={size[0]},{size[1]}", "--host-resolver-rules=MAP * ~NOTFOUND , EXCLUDE 127.0.0.1",
                     "--disable-background-networking", "--no-first-run"):
        options.add_argument(argument)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
    driver = webdriver.Chrome(options=options, service=Service(driver_path))
    try:
        from selenium.common.exceptions import TimeoutException

        driver.get(url)
        deadline = time.monotonic() + seconds
        previous = False
        misses = 0
        while True:
            time.sleep(2.0)
            try:
                png = driver.get_screenshot_as_png()
            except TimeoutException:  # a busy machine's software renderer may miss the driver's 10 s
                misses += 1
                if misses == 3:
                    raise
                continue
            image = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)[:, :, ::-1]
            now = ready(image)
            if (now and previous) or time.monotonic() > deadline:  # drawn twice: the recording is loaded
                break
            previous = now
        console = driver.get_log("browser")
        requested = []
        for entry in driver.get_log("performance"):
            message = json.loads(entry["message"])["message"]
            if message.get("method") == "Network.requestWillBeSent":
                requested.append(message["params"]["request"]["url"])
    finally:
        driver.quit()
    return Page(image, console, requested)
