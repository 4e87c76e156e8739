"""The live page in a real headless Chromium (Debian's chromium + chromium-driver, through selenium),
against a real `sbmb run --board sim --live` (the simulated bike in real time). One browser session and
one run shared by the module's tests."""

import io
import os
import signal
import subprocess
import sys
import tomllib

import pytest

from chromium import headless_chromium, live_view_url, needs_chromium

pytestmark = needs_chromium

WAIT_S = 60.0  # generous: the machine may be loaded; every wait is on a condition


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """`sbmb run --board sim --live 127.0.0.1:0`: (url, overlay path); SIGTERM at the end (its duration
    only bounds a run this fixture could not end: the tests, however slow, end it)."""
    tmp = tmp_path_factory.mktemp("live")
    overlay = tmp / "tunables.toml"
    sbmb = os.path.join(os.path.dirname(sys.executable), "sbmb")
    proc = subprocess.Popen([sbmb, "run", "--board", "sim", "--live", "127.0.0.1:0", "--duration", "3600",
                             "--tunables", str(overlay), "--log", str(tmp / "run.csv")],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    output = []
    url = live_view_url(proc, output)
    yield url, overlay
    proc.send_signal(signal.SIGTERM)
    rest = proc.communicate(timeout=10)[0]
    assert proc.returncode == 0, "".join(output) + rest


@pytest.fixture(scope="module")
def page(run):
    with headless_chromium(capabilities={"goog:loggingPrefs": {"browser": "ALL"}}) as driver:
        driver.get(run[0])
        wait_for(driver, "return window.sbmbLive.latest !== null && window.sbmbLive.info !== null "
                         "&& window.sbmbLive.params.length > 0")
        yield driver


def wait_for(driver, script, timeout_s=WAIT_S):
    from selenium.webdriver.support.ui import WebDriverWait

    return WebDriverWait(driver, timeout_s, poll_frequency=0.05).until(lambda d: d.execute_script(script))


def loop_time(driver):
    return driver.execute_script("return window.sbmbLive.latest.t_s")


def test_the_page_loads_with_no_console_errors(page):
    assert page.title == "sbmb live"
    assert page.find_element("id", "source").text.startswith("live · sim · riding-lqr")
    problems = [e for e in page.get_log("browser") if e["level"] in ("SEVERE", "WARNING")]
    assert problems == []


def test_the_charts_and_the_attitude_move(page):
    canvases = ("chart-lean", "chart-motor", "chart-wheel", "chart-ride", "chart-timing", "attitude")
    grab = "return [%s]" % ", ".join("document.getElementById('%s').toDataURL()" % c for c in canvases)
    before, t0 = page.execute_script(grab), loop_time(page)
    wait_for(page, "return window.sbmbLive.latest.t_s > %r" % (t0 + 1.0))
    after = page.execute_script(grab)
    moved = [name for name, a, b in zip(canvases, before, after) if a != b]
    assert {"chart-lean", "chart-motor", "chart-wheel", "attitude"} <= set(moved)
    assert page.find_element("id", "state").text in ("CALIBRATING", "DISARMED", "ARMED")


def test_pause_zoom_and_window(page):
    page.find_element("id", "pause").click()
    end = page.execute_script("return window.sbmbLive.view.end")
    t0 = loop_time(page)
    wait_for(page, "return window.sbmbLive.latest.t_s > %r" % (t0 + 0.3))
    # the view stood still
    assert end is not None and page.execute_script("return window.sbmbLive.view.end") == end
    page.find_element("css selector", "#window option[value='30']").click()
    assert page.execute_script("return window.sbmbLive.view.span") == 30
    page.execute_script("document.getElementById('chart-lean').dispatchEvent(new WheelEvent('wheel', "
                        "{deltaY: -100}))")
    assert page.execute_script("return window.sbmbLive.view.span") == pytest.approx(24.0)
    page.find_element("id", "pause").click()
    assert page.execute_script("return window.sbmbLive.view.end") is None
    page.find_element("css selector", "#window option[value='10']").click()


def param_row(page, name):
    return page.find_element("css selector", "tr[data-name='%s']" % name)


def type_value(page, name, text):
    from selenium.webdriver.common.keys import Keys

    box = param_row(page, name).find_element("tag name", "input")
    box.click()
    box.send_keys(Keys.CONTROL, "a")
    box.send_keys(text, Keys.ENTER)


def test_a_parameter_typed_in_the_page_reaches_the_loop_then_the_saved_overlay(page, run):
    message = page.find_element("id", "params-message")
    type_value(page, "balance.target_deg", "99")
    wait_for(page, "return document.getElementById('params-message').textContent.includes('out of range')")
    assert "balance.target_deg: 99 deg is out of range [-5, 5]" in message.text
    type_value(page, "balance.target_deg", "1.5")
    # the loop's own telemetry rows carry the new target once it swapped it in
    wait_for(page, "return Math.abs(window.sbmbLive.latest.target_deg - 1.5) < 1e-9")
    wait_for(page, "return document.querySelector(\"tr[data-name='balance.target_deg'] .badge\").textContent "
             "== 'applied'")
    page.find_element("id", "save").click()
    wait_for(page, "return document.getElementById('params-message').textContent.startsWith('saved to')")
    assert message.text == "saved to %s" % run[1]
    assert tomllib.loads(run[1].read_text())["balance"] == {"target_deg": 1.5}
    wait_for(page, "return document.querySelector(\"tr[data-name='balance.target_deg'] .badge\").textContent "
             "== 'saved'")


def test_the_disarm_button_goes_through_the_supervisor(page):
    # the sim run arms itself as a test stand once calibrated (1 s after it started, however the tests ran)
    wait_for(page, "return document.getElementById('state').textContent == 'armed'")
    page.find_element("id", "disarm").click()
    wait_for(page, "return document.getElementById('arm-message').textContent == 'disarmed'")
    wait_for(page, "return document.getElementById('state').textContent == 'disarmed'")
    page.find_element("id", "disarm").click()
    wait_for(page, "return document.getElementById('arm-message').textContent.startsWith('not armed')")
    assert "error" in page.find_element("id", "arm-message").get_attribute("class")


def test_a_screenshot_is_not_blank(page, tmp_path):
    from PIL import Image

    image = Image.open(io.BytesIO(page.get_screenshot_as_png())).convert("RGB")
    small = image.resize((350, 250))
    colours = small.getcolors(maxcolors=350 * 250)
    background = max(colours)[0] / (350 * 250)
    assert len(colours) > 200 and background < 0.8  # drawn charts, text and the bike, not one flat colour
    image.save(tmp_path / "live.png")
