"""Screenshots of the studio's panes for the README, taken in headless chromium.

Usage::

    python benchmarks/studio_screenshots.py [--out docs]

Opens a copy of the paper's ruleset, drags the right breakpoint of ``e``'s ``Z`` term to 0.5,
picks a point on the surface, runs the replay of the paper's case, then adds a rule sentence with
a misspelt term (to show a message next to its field) and opens the save dialog; writes
``studio_page.png`` (the whole page) and ``studio_<pane>.png`` for each pane.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys

from fuzzyrled.studio.headless import chromium, serve, wait_idle
from fuzzyrled.studio.session import open_session

HERE = Path(__file__).resolve().parent
PAPER = HERE.parent / "rulesets" / "rled_avoidance.yaml"
PANES = ("variables", "rules", "surface", "viewer", "replay")

SETUP = """
const studio = window.studio;
const z = studio.handles().find((h) => h.termName === 'Z' && h.param === 'c');
const b = studio.handles().find((h) => h.termName === 'Z' && h.param === 'b');
const canvas = document.getElementById('terms-canvas'), box = canvas.getBoundingClientRect();
const at = (x, type) => canvas.dispatchEvent(new PointerEvent(type, {
  clientX: box.left + x, clientY: box.top + z.py, pointerId: 1, bubbles: true }));
at(z.px, 'pointerdown');
at(z.px + (0.5 - 0.3) * (z.px - b.px) / 0.3, 'pointermove');
at(z.px, 'pointerup');
studio.state.view.point = { d: 0.55, e: 0.2 };
"""


def wait(condition, timeout: float = 300.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError("the page did not get there")
        time.sleep(0.1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=HERE.parent / "docs")
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="studio-shots-"))
    shutil.copy(PAPER, folder / PAPER.name)
    session = open_session(str(folder / PAPER.name), folder)
    driver = chromium(1400, 1900)
    try:
        with serve(session) as url:
            driver.get(url)
            wait_idle(driver)
            driver.find_element(By.CSS_SELECTOR, "[data-variable='e']").click()
            driver.execute_script(SETUP)
            wait_idle(driver)
            driver.execute_script("window.studio.evaluate()")
            wait_idle(driver)
            driver.find_element(By.ID, "replay-run").click()
            wait(lambda: driver.find_elements(By.ID, "replay-workspace"))
            time.sleep(1.0)  # the images decode
            args.out.mkdir(parents=True, exist_ok=True)
            for pane in ("variables", "surface", "viewer", "replay"):
                element = driver.find_element(By.ID, f"pane-{pane}")
                element.screenshot(str(args.out / f"studio_{pane}.png"))
            driver.save_screenshot(str(args.out / "studio_page.png"))
            driver.find_element(By.ID, "add-rule").click()
            wait_idle(driver)
            sentence = driver.find_element(By.CSS_SELECTOR, ".sentence input")
            sentence.send_keys(Keys.CONTROL, "a")
            sentence.send_keys("if d is FLL and e is Z then F is LS\n")
            wait_idle(driver)
            driver.find_element(By.ID, "pane-rules").screenshot(str(args.out / "studio_rules.png"))
            driver.find_element(By.CSS_SELECTOR, ".sentence button").click()  # valid again
            wait_idle(driver)
            driver.find_element(By.ID, "save").click()
            wait(lambda: driver.find_element(By.ID, "diff-dialog").get_attribute("open"))
            driver.find_element(By.ID, "diff-dialog").screenshot(str(args.out / "studio_save.png"))
    finally:
        driver.quit()
        shutil.rmtree(folder, ignore_errors=True)
    print(f"wrote {', '.join(f'studio_{p}.png' for p in (*PANES, 'page', 'save'))} to {args.out}")


if __name__ == "__main__":
    main()
