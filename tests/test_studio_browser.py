"""The studio in a real headless browser (Debian's chromium through Selenium).

Open the paper's ruleset, drag the right breakpoint of ``e``'s ``Z`` term, check the surface
changed where ``Z`` grew and nowhere else, save, check the file differs only in that number and
still validates; break a rule and read the CLI's message next to it; run the replay.

Skipped when chromium is not installed, except in CI (``CI=true``), where it must run.
"""

import base64
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from fuzzyrled.studio.headless import browser_available

if not browser_available():
    if os.environ.get("CI") == "true":
        pytest.fail("CI: chromium, chromedriver and selenium are needed (see .ci/run)")
    pytest.skip("chromium / chromedriver / selenium not installed", allow_module_level=True)

from selenium.webdriver.common.action_chains import ActionChains  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.common.keys import Keys  # noqa: E402
from selenium.webdriver.support.ui import Select  # noqa: E402
from typer.testing import CliRunner  # noqa: E402

from cli.main import app as cli  # noqa: E402
from fuzzyrled.studio.headless import chromium, serve, wait_idle  # noqa: E402
from fuzzyrled.studio.session import open_session  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
# the planner ruleset before issue 13, frozen: the tests edit known lines and numbers
PAPER = ROOT / "tests" / "data" / "rled_avoidance_v1.yaml"


@pytest.fixture(scope="module")
def driver():
    browser = chromium()
    yield browser
    browser.quit()


@pytest.fixture
def page(driver, tmp_path):
    shutil.copy(PAPER, tmp_path / "rled_avoidance.yaml")
    session = open_session(str(tmp_path / "rled_avoidance.yaml"), tmp_path)
    with serve(session) as url:
        driver.get(url)
        wait_idle(driver)
        yield driver, tmp_path / "rled_avoidance.yaml"


def surface(driver) -> tuple[np.ndarray, np.ndarray]:
    s = driver.execute_script("return window.studio.state.result.surface")
    z = np.frombuffer(base64.b64decode(s["z"]), dtype="<f4").reshape(len(s["y"]), len(s["x"]))
    return z, np.array(s["y"])


def at(driver, css: str):
    return driver.find_element(By.CSS_SELECTOR, css)


def path_css(path: list) -> str:
    import json

    return f"[data-path='{json.dumps(path, separators=(',', ':'))}']"


def wait_for(condition, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.05)
    raise TimeoutError("condition not met")


def drag_z_right_breakpoint(driver, to: float) -> None:
    at(driver, "[data-variable='e']").click()
    handles = {
        h["param"]: h
        for h in driver.execute_script("return window.studio.handles()")
        if h["termName"] == "Z"
    }
    b, c = handles["b"], handles["c"]  # b = 0.0 and c = 0.3 [rad]: pixels per radian from them
    per_unit = (c["px"] - b["px"]) / 0.3
    canvas = at(driver, "#terms-canvas")
    size = canvas.size
    start = (c["px"] - size["width"] / 2, c["py"] - size["height"] / 2)
    move = round((to - 0.3) * per_unit)
    chain = ActionChains(driver).move_to_element_with_offset(canvas, *map(round, start))
    chain.click_and_hold()
    for _ in range(4):
        chain.move_by_offset(move / 4, 0)
    chain.release().perform()
    wait_idle(driver)


def test_dragging_z_changes_the_surface_where_z_grew_and_saves_only_that_number(page):
    driver, file = page
    before, e = surface(driver)
    drag_z_right_breakpoint(driver, to=0.5)
    c = driver.execute_script("return window.studio.state.data.inputs.e.terms.Z.c")
    assert 0.45 <= c <= 0.55  # where the pointer went (the drag snaps to 0.01 rad)
    field = at(driver, path_css(["inputs", "e", "terms", "Z", "c"]))
    assert float(field.get_attribute("value")) == c  # the table follows the drag
    after, _ = surface(driver)
    changed = (before != after).any(axis=1)
    assert changed.any()
    assert (e[changed] > 0.0).all() and (e[changed] < c).all()  # only where Z grew
    at(driver, "#save").click()
    wait_for(lambda: at(driver, "#diff-dialog").get_attribute("open") is not None)
    diff = at(driver, "#diff-text").text
    assert f"c: {c}}}" in diff and "c: 0.3}" in diff
    at(driver, "#diff-confirm").click()
    wait_for(lambda: at(driver, "#status").text.startswith("saved"))
    original, saved = PAPER.read_text(encoding="utf-8"), file.read_text(encoding="utf-8")
    changes = [
        (old, new)
        for old, new in zip(original.splitlines(), saved.splitlines(), strict=True)
        if old != new
    ]
    assert changes == [
        (
            "      Z:  {type: triangle, a: -0.3, b: 0.0, c: 0.3}                  # zero (ours)",
            f"      Z:  {{type: triangle, a: -0.3, b: 0.0, c: {c}}}                  # zero (ours)",
        )
    ]
    result = CliRunner().invoke(cli, ["validate", str(file)])
    assert result.exit_code == 0, result.output


def test_undo_brings_back_the_breakpoint_and_redo_the_drag(page):
    driver, _ = page
    drag_z_right_breakpoint(driver, to=0.6)
    dragged = driver.execute_script("return window.studio.state.data.inputs.e.terms.Z.c")
    at(driver, "#undo").click()
    wait_idle(driver)
    assert driver.execute_script("return window.studio.state.data.inputs.e.terms.Z.c") == 0.3
    at(driver, "#redo").click()
    wait_idle(driver)
    assert driver.execute_script("return window.studio.state.data.inputs.e.terms.Z.c") == dragged


def test_a_broken_rule_shows_the_clis_message_beside_it_and_blocks_saving(page):
    driver, file = page
    at(driver, "#add-rule").click()
    wait_idle(driver)
    sentence = at(driver, path_css(["rules", "list", 0]) + " input")
    sentence.send_keys(Keys.CONTROL, "a")  # clear() would fire a change (and a re-render)
    sentence.send_keys("if d is FLL then F is Z\n")
    wait_idle(driver)
    host = at(driver, ".sentence" + path_css(["rules", "list", 0]))
    message = host.find_element(By.CSS_SELECTOR, ".issue").text
    assert message.startswith(f"{file}:")
    assert "rules.list[0]" in message and "FLL" in message and "did you mean 'FL'?" in message
    assert at(driver, "#status").text == "1 problem: not saveable"
    assert not at(driver, "#save").is_enabled()
    # a folded triangle typed in the table: the message sits in the row of the term
    at(driver, "[data-variable='e']").click()
    field = at(driver, path_css(["inputs", "e", "terms", "Z", "c"]))
    field.send_keys(Keys.CONTROL, "a")
    field.send_keys("-0.5\n")
    wait_idle(driver)
    row = at(driver, "tr" + path_css(["inputs", "e", "terms", "Z"]))
    assert "expected a <= b <= c with a < c" in row.find_element(By.CSS_SELECTOR, ".issue").text
    assert file.read_bytes() == PAPER.read_bytes()


def test_a_rule_cell_picked_in_the_grid_changes_the_surface(page):
    driver, _ = page
    before, _ = surface(driver)
    Select(at(driver, path_css(["rules", "table", "cells", "Z", 0]))).select_by_value("LVB")
    wait_idle(driver)
    after, _ = surface(driver)
    assert (before != after).any()
    assert driver.execute_script("return window.studio.state.data.rules.table.cells.Z[0]") == "LVB"


def test_the_replay_runs_the_paper_case_and_the_quick_sweep_reports_its_rate(page):
    driver, _ = page
    at(driver, "#replay-run").click()
    wait_for(lambda: driver.find_elements(By.CSS_SELECTOR, "#replay-workspace"), timeout=300)
    metrics = at(driver, "#replay-metrics").text
    assert "reached_goal true" in metrics and "status goal" in metrics
    assert at(driver, "#replay-status").text.startswith("paper_case1: goal")
    assert driver.find_elements(By.CSS_SELECTOR, "#replay-animation")
    at(driver, "#replay-sweep").click()
    wait_for(lambda: at(driver, "#replay-status").get_attribute("data-success"), timeout=300)
    assert "quick sweep (16 samples" in at(driver, "#replay-status").text


def test_a_gaussians_width_and_peak_are_dragged_apart(driver, tmp_path):
    shutil.copy(ROOT / "rulesets" / "tipper.yaml", tmp_path / "tipper.yaml")
    session = open_session(str(tmp_path / "tipper.yaml"), tmp_path)
    with serve(session) as url:
        driver.get(url)
        wait_idle(driver)
        canvas = at(driver, "#terms-canvas")
        size = canvas.size

        def drag(param: str, pixels: int) -> dict:
            handles = driver.execute_script("return window.studio.handles()")
            h = next(h for h in handles if h["termName"] == "good" and h["param"] == param)
            start = (round(h["px"] - size["width"] / 2), round(h["py"] - size["height"] / 2))
            chain = ActionChains(driver).move_to_element_with_offset(canvas, *start)
            chain.click_and_hold().move_by_offset(pixels, 0).release().perform()
            wait_idle(driver)
            return driver.execute_script(
                "return window.studio.state.data.inputs.service.terms.good"
            )

        widened = drag("sigma", 30)  # the width handle sits at mean + sigma
        assert widened["mean"] == 5.0 and widened["sigma"] > 1.5
        moved = drag("mean", -30)
        assert moved["mean"] < 5.0 and moved["sigma"] == widened["sigma"]
        assert driver.execute_script("return window.studio.state.result.valid")


def test_renaming_and_moving_terms_carries_the_rule_table_along(page):
    driver, _ = page
    before, _ = surface(driver)

    def term_row(variable: str, term: str):
        return at(
            driver,
            "tr" + path_css(["inputs" if variable in "de" else "outputs", variable, "terms", term]),
        )

    # move d's L (a column of the table) down, e's SN (a row) up: the same rules, another order
    at(driver, "[data-variable='d']").click()
    term_row("d", "L").find_element(By.CSS_SELECTOR, "button[title='move down']").click()
    wait_idle(driver)
    at(driver, "[data-variable='e']").click()
    term_row("e", "SN").find_element(By.CSS_SELECTOR, "button[title='move up']").click()
    wait_idle(driver)
    # rename F's Z (an output term used in cells) and e's Z (a row)
    at(driver, "[data-variable='F']").click()
    name = at(driver, path_css(["outputs", "F", "terms", "Z", "@name"]))
    name.send_keys(Keys.CONTROL, "a")
    name.send_keys("ZERO\n")
    wait_idle(driver)
    at(driver, "[data-variable='e']").click()
    name = at(driver, path_css(["inputs", "e", "terms", "Z", "@name"]))
    name.send_keys(Keys.CONTROL, "a")
    name.send_keys("ZE\n")
    wait_idle(driver)
    # (key order read in the page: the driver's JSON sorts the keys of an object)
    order = "return Object.keys(window.studio.state.data.%s)"
    assert driver.execute_script(order % "inputs.d.terms")[:3] == ["FL", "CL", "L"]
    assert driver.execute_script(order % "rules.table.cells") == ["SN", "BN", "ZE", "SP", "BP"]
    cells = driver.execute_script("return window.studio.state.data.rules.table.cells")
    assert cells["BN"] == ["LS", "RS", "ZERO", "LVB", "LVB", "LS"]
    assert driver.execute_script("return window.studio.state.result.valid")
    after, _ = surface(driver)
    np.testing.assert_array_equal(before, after)  # the same rule base, the same surface
    # deleting a column term drops its column; undo brings everything back
    at(driver, "[data-variable='d']").click()
    term_row("d", "CR").find_element(By.CSS_SELECTOR, "button[title='delete']").click()
    wait_idle(driver)
    assert len(driver.execute_script("return window.studio.state.data.rules.table.cells.BN")) == 5
    at(driver, "#undo").click()
    wait_idle(driver)
    np.testing.assert_array_equal(before, surface(driver)[0])
