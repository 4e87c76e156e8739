"""The live page explains itself, in a real headless Chromium 1280 px wide: any field of the telemetry
row can be charted, each parameter says what it does in view, the PWM at rest is explained, nothing is
cut, the sim's modelled step time is labelled so, and a replay's page hides what cannot act."""

import pytest

from chromium import headless_chromium, needs_chromium
from live_loop import SimLoop
from sbmb.core.telemetry import FIELDS, TEXT_FIELDS
from sbmb.live.registry import TARGET_HELP
from test_browser import run, wait_for  # noqa: F401 (run: the sim run fixture)

pytestmark = needs_chromium

WAIT_S = 60.0
MEANING = {name: meaning for name, _, meaning in FIELDS}


@pytest.fixture(scope="module")
def browser():
    with headless_chromium(window_size="1280,900") as driver:
        yield driver


@pytest.fixture(scope="module")
def page(run, browser):  # noqa: F811
    browser.get(run[0])
    wait_for(browser, "return window.sbmbLive.latest !== null && window.sbmbLive.info !== null "
                      "&& window.sbmbLive.params.length > 0 && (window.sbmbLive.fields || []).length > 0",
             WAIT_S)
    return browser


def test_any_field_of_the_row_can_be_added_to_a_chart(page):
    from selenium.webdriver.support.ui import Select

    wait_for(page, "return window.sbmbLive.fields.includes('true_steer_deg')", WAIT_S)
    row = page.execute_script("return window.sbmbLive.latest")
    picker = Select(page.find_element("id", "field-picker"))
    listed = [o.get_attribute("value") for o in picker.options]
    numeric = {k for k, v in row.items() if isinstance(v, (int, float)) and not isinstance(v, bool)} - {"t_s"}
    assert numeric <= set(listed)  # every number the row carries
    assert not set(listed) & set(TEXT_FIELDS)  # text (state, fault) has no chart
    assert {"gyr_raw_x_rad_s", "drive_pwm", "true_steer_deg", "voltage_v"} <= set(listed)
    picker.select_by_value("gyr_raw_x_rad_s")
    help_text = page.find_element("id", "field-help").text
    assert help_text.startswith("gyr_raw_x_rad_s: " + MEANING["gyr_raw_x_rad_s"])
    page.find_element("id", "add-chart").click()
    box = page.find_element("css selector", "#custom-charts .custom-chart[data-key='gyr_raw_x_rad_s']")
    canvas = box.find_element("tag name", "canvas")
    assert canvas.size["height"] > 100 and canvas.size["width"] > 500
    grab = "return arguments[0].toDataURL()"
    before, t0 = page.execute_script(grab, canvas), page.execute_script("return window.sbmbLive.latest.t_s")
    wait_for(page, "return window.sbmbLive.latest.t_s > %r" % (t0 + 1.0), WAIT_S)
    wait_for(page, "return document.querySelector('#custom-charts canvas').toDataURL() !== '%s'" % before,
             WAIT_S)
    spec = page.execute_script("const c = window.sbmbLive.charts[window.sbmbLive.charts.length - 1];"
                               "return [c.spec.title, c.spec.left.unit, c.spec.series[0].key]")
    assert spec == ["gyr_raw_x_rad_s", "rad/s", "gyr_raw_x_rad_s"]
    charts = page.execute_script("return window.sbmbLive.charts.length")
    box.find_element("tag name", "button").click()
    assert page.find_elements("css selector", "#custom-charts .custom-chart") == []
    assert page.execute_script("return window.sbmbLive.charts.length") == charts - 1


def test_each_parameter_says_what_it_does_in_view(page):
    params = page.execute_script("return window.sbmbLive.params")
    assert len(params) >= 1
    for p in params:
        help_row = page.find_element("css selector", "tr[data-help='%s']" % p["name"])
        assert help_row.is_displayed()
        assert help_row.text.startswith(p["help"]) and len(p["help"]) > 10, p["name"]
    target = page.find_element("css selector", "tr[data-help='balance.target_deg']").text
    assert target.startswith(TARGET_HELP)
    assert "trim" in target and "returns to the balance point" in target and "settles at a speed" in target
    note = page.find_element("id", "note-motor")
    assert note.is_displayed()
    assert ("dead-zone compensation" in note.text and "[actuator] driver" in note.text
            and "--config" in note.text)


# Every visible element: its box within its parent's (1 px of rounding), and the text of every cell,
# parameter name and button whole (nothing clipped behind an ellipsis or overflow: hidden).
OVERFLOWS = """
const out = [];
const name = (e) => e.tagName.toLowerCase() + (e.id ? "#" + e.id : "") +
  (e.className && typeof e.className === "string" ? "." + e.className.split(" ").join(".") : "") +
  (e.dataset && e.dataset.name ? "[" + e.dataset.name + "]" : "");
const pageWidth = document.documentElement.scrollWidth;
if (pageWidth > window.innerWidth) out.push("page " + pageWidth);
for (const e of document.body.querySelectorAll("*")) {
  if (!e.getClientRects().length || ["OPTION", "SCRIPT"].includes(e.tagName)) continue;
  const p = e.parentElement, r = e.getBoundingClientRect(), q = p.getBoundingClientRect();
  if (r.width && (r.left < q.left - 1 || r.right > q.right + 1)) out.push(name(e) + " outside " + name(p));
  if (e.scrollWidth > e.clientWidth + 1 && getComputedStyle(e).overflowX !== "visible")
    out.push(name(e) + " clipped");
}
for (const e of document.querySelectorAll(".pname, td, button, th, label, h2, .tag, .state")) {
  if (e.getClientRects().length && e.scrollWidth > e.clientWidth + 1)
    out.push(name(e) + " cut: " + e.textContent);
}
return [window.innerWidth, out];
"""


def test_nothing_is_cut_at_1280_px(page):
    width, problems = page.execute_script(OVERFLOWS)
    assert 1200 <= width <= 1280
    assert problems == []
    names = page.execute_script("return [...document.querySelectorAll('.pname')].map((e) => "
                                "[e.textContent, e.scrollWidth, e.clientWidth, "
                                "e.getBoundingClientRect().right, "
                                "e.closest('td').getBoundingClientRect().right])")
    assert len(names) >= 1
    for text, scroll, client, right, cell_right in names:
        assert scroll <= client + 1 and right <= cell_right + 1, text


def test_the_sims_step_time_is_labelled_modelled(page):
    label = page.execute_script("return window.sbmbLive.charts.find((c) => c.spec.title === 'loop timing')"
                                ".spec.series.find((s) => s.key === 'step_us').label")
    assert "modelled" in label and "not measured" in label


def test_a_replays_page_hides_what_cannot_act(browser):
    from sbmb.commands.replay import show_live
    from sbmb.params import load_params

    loop = SimLoop()
    loop.run(400)  # a short recorded run: calibrating, then armed
    seen = {}

    def look(server):
        browser.get(server.page_url)
        wait_for(browser, "return window.sbmbLive.info !== null && window.sbmbLive.latest !== null", WAIT_S)
        wait_for(browser, "return document.getElementById('supervisor-box').hidden", WAIT_S)
        ids = ("supervisor-box", "arm", "disarm", "reset", "save", "revert", "drive-box", "params-box",
               "charts")
        seen.update({i: browser.find_element("id", i).is_displayed() for i in ids})
        seen["label"] = browser.execute_script(
            "return window.sbmbLive.charts.find((c) => c.spec.title === 'loop timing')"
            ".spec.series.find((s) => s.key === 'step_us').label")
        seen["source"] = browser.find_element("id", "source").text

    show_live(loop.rows, "127.0.0.1:0", load_params(), {"controller": "lqr-fast"}, 0.0, look)
    assert seen["source"].startswith("replay")
    hidden = {"supervisor-box", "arm", "disarm", "reset", "save", "revert", "drive-box"}
    assert {i for i in hidden if seen[i]} == set()
    assert seen["charts"]
    assert "modelled" not in seen["label"]  # a replay's info names no sim board


def test_nothing_is_cut_at_1280_px_with_the_standing_lqrs_parameters(browser, tmp_path):
    from test_server import Live

    s = Live(tmp_path)  # lqr-fast: the gains and the LQR weights, the longest names
    s.loop.run(200)
    s.loop.start_realtime()
    try:
        browser.get(s.server.page_url)
        wait_for(browser, "return window.sbmbLive.latest !== null && window.sbmbLive.params.length >= 8",
                 WAIT_S)
        width, problems = browser.execute_script(OVERFLOWS)
        names = browser.execute_script("return [...document.querySelectorAll('.pname')].map((e) => "
                                       "e.textContent)")
    finally:
        s.loop.stop()
        s.close()
    assert 1200 <= width <= 1280
    assert "controller.k_wheel" in names and "lqr.q_wheel" in names
    assert problems == []
