"""``/viz`` and ``/viz/tail`` in a real headless Chromium (Debian's ``chromium`` and
``chromium-driver``, driven by Selenium), against the real server: the example request is
forecast and drawn (K mode paths, the Tail Index as the JSON says it), the screenshot is not
blank, and the page asks nothing of any other origin. ``SAML_VIZ_SCREENSHOTS=DIR`` keeps the
screenshots and ``SAML_VIZ_CHECKPOINT=models/highway/model.pt`` serves that model instead of the
tiny one (README's figures come from here)."""

from __future__ import annotations

import io
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from tests.service.conftest import make_settings, start_in_thread, stop_service

webdriver = pytest.importorskip("selenium.webdriver")
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")
pytestmark = pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER),
                                reason="no headless browser: apt-get install chromium chromium-driver")


@pytest.fixture(scope="module")
def viz_service(tiny_checkpoint):
    checkpoint = Path(os.environ.get("SAML_VIZ_CHECKPOINT") or tiny_checkpoint)
    svc = start_in_thread(make_settings(checkpoint, tail_events_top_categories=5))
    yield svc
    stop_service(svc)


@pytest.fixture(scope="module")
def browser():
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
                "--window-size=1600,1000", "--no-proxy-server"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"performance": "ALL", "browser": "ALL"})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.set_page_load_timeout(60)
    yield driver
    driver.quit()


def _requested_urls(driver) -> list[str]:
    urls = []
    for entry in driver.get_log("performance"):
        msg = json.loads(entry["message"])["message"]
        if msg["method"] == "Network.requestWillBeSent":
            urls.append(msg["params"]["request"]["url"])
    return urls


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=float)


def _keep(driver, name: str) -> None:
    folder = os.environ.get("SAML_VIZ_SCREENSHOTS")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        driver.save_screenshot(str(Path(folder) / name))


def test_viz_draws_the_example_forecast_and_stays_on_its_origin(viz_service, browser):
    origin = f"http://127.0.0.1:{viz_service.runtime.http_port}"
    example = json.loads((REPO / "examples/predict_highway.json").read_text())
    expected = viz_service.http.post("/predict", json=example).json()["predictions"]
    browser.get_log("performance")  # drop what came before
    browser.get(f"{origin}/viz")
    WebDriverWait(browser, 30).until(
        lambda d: len(d.find_elements(By.CSS_SELECTOR, "#example option")) > 1)
    browser.find_element(By.CSS_SELECTOR, "#example option[value='predict_highway.json']").click()
    WebDriverWait(browser, 30).until(lambda d: d.find_element(By.ID, "request").get_property("value"))
    browser.find_element(By.ID, "forecast").click()
    WebDriverWait(browser, 60).until(lambda d: d.execute_script("return window.__viz.ready"))

    k = len(expected[0]["modes"])
    paths = browser.find_elements(By.CSS_SELECTOR, "path.mode")
    assert len(paths) == k * len(expected) == browser.execute_script("return window.__viz.modePaths")
    red = [p for p in paths if p.get_attribute("stroke") == "#d00000"]
    assert len(red) == len(expected)  # one most likely mode per target
    shown = [e.text for e in browser.find_elements(By.CSS_SELECTOR, "#panel .ti")]
    assert [s.split()[1] for s in shown] == [f"{p['tail_index']:.3f}" for p in expected]
    assert len(browser.find_elements(By.CSS_SELECTOR, "#panel .bar")) == 14 * len(expected)

    image = _pixels(browser.get_screenshot_as_png())
    assert image.std() > 10, "the screenshot is blank"
    _keep(browser, "viz.png")
    outside = [u for u in _requested_urls(browser) if not u.startswith(origin) and not u.startswith("data:")]
    assert outside == []
    assert not [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]


def test_viz_tail_lists_the_tail_events_and_opens_one(viz_service, browser):
    origin = f"http://127.0.0.1:{viz_service.runtime.http_port}"
    example = json.loads((REPO / "examples/predict_highway.json").read_text())
    for i in range(3):
        assert viz_service.http.post("/predict", json={**example, "scene_id": f"tail-{i}"}).status_code == 200
    events = viz_service.http.get("/v1/tail-events").json()["events"]
    browser.get(f"{origin}/viz/tail")
    WebDriverWait(browser, 30).until(lambda d: len(d.find_elements(By.CSS_SELECTOR, "#events tbody tr")) == len(events))
    rows = browser.find_elements(By.CSS_SELECTOR, "#events tbody tr")
    assert [r.get_attribute("data-id") for r in rows] == [str(e["id"]) for e in events]  # newest first
    browser.find_element(By.CSS_SELECTOR, "#events th[data-key='tail_index']").click()  # sort by TI
    tis = [float(r.find_elements(By.TAG_NAME, "td")[3].text)
           for r in browser.find_elements(By.CSS_SELECTOR, "#events tbody tr")]
    assert tis == sorted(tis, reverse=True)
    _keep(browser, "viz_tail.png")
    browser.find_elements(By.CSS_SELECTOR, "#events tbody tr")[0].click()
    WebDriverWait(browser, 60).until(lambda d: "/viz?event=" in d.current_url
                                     and d.execute_script("return window.__viz.ready"))
    assert len(browser.find_elements(By.CSS_SELECTOR, "path.mode")) > 0


def test_plot_html_is_one_self_contained_page_of_the_chosen_windows(tiny_checkpoint, tmp_path, browser):
    from model.training.evaluate import plot_forecasts
    from tests.synthetic import write_synthetic_shards

    shards = write_synthetic_shards(tmp_path / "sim", n=40)
    (page,) = plot_forecasts(str(tiny_checkpoint), f"sim:{shards}", None, split=None, indices=[0, 1], worst=2,
                             html=tmp_path / "report.html")
    text = page.read_text()
    assert "<script src=" not in text and "<link rel=\"stylesheet\"" not in text
    browser.get_log("performance")
    browser.get(page.as_uri())
    WebDriverWait(browser, 30).until(lambda d: d.execute_script("return window.__viz.ready"))
    assert len(browser.find_elements(By.CSS_SELECTOR, "#example option")) == 1 + 4  # 2 chosen + 2 worst
    k = len(browser.find_elements(By.CSS_SELECTOR, "path.mode"))
    assert k == 6 and len(browser.find_elements(By.CSS_SELECTOR, "polyline.truth")) == 1
    urls = [u for u in _requested_urls(browser) if not u.startswith("data:")]
    assert urls == [page.as_uri()]  # the file itself, nothing else
