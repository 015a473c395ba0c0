"""Drive the studio without a person: a server in a thread and Debian's chromium through Selenium.

For the browser tests (``tests/test_studio_browser.py``), the latency benchmark
(``benchmarks/bench_studio.py``) and the screenshots of the README (``docs/studio_*.png``).
Selenium is a test dependency, imported when :func:`chromium` is called.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

from fuzzyrled.studio.session import Session

__all__ = ["CHROMEDRIVER", "CHROMIUM", "browser_available", "chromium", "serve", "wait_idle"]

CHROMIUM = os.environ.get("FUZZYRLED_CHROMIUM", "/usr/bin/chromium")
CHROMEDRIVER = os.environ.get("FUZZYRLED_CHROMEDRIVER", "/usr/bin/chromedriver")


def browser_available() -> bool:
    """Whether chromium and its driver are installed (and Selenium importable)."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return False
    found = [os.path.exists(p) or shutil.which(p) is not None for p in (CHROMIUM, CHROMEDRIVER)]
    return all(found)


@contextlib.contextmanager
def serve(session: Session) -> Iterator[str]:
    """Run the studio on ``session`` in a thread, on a free loopback port; yields its URL."""
    import uvicorn

    from fuzzyrled.studio.server import create_app

    token = secrets.token_urlsafe(16)
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.bind(("127.0.0.1", 0))
    sock.listen(64)
    config = uvicorn.Config(create_app(session, token), log_level="warning", lifespan="off")
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started and time.monotonic() < deadline:
        time.sleep(0.02)
    try:
        yield f"http://127.0.0.1:{sock.getsockname()[1]}/?token={token}"
    finally:
        server.should_exit = True
        thread.join(timeout=10)
        sock.close()


def chromium(width: int = 1360, height: int = 1700) -> Any:
    """A headless chromium driven by its chromedriver (no network needed, no download)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for argument in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--force-device-scale-factor=1",
        f"--window-size={width},{height}",
    ):
        options.add_argument(argument)
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)


def wait_idle(driver: Any, timeout: float = 60.0) -> None:
    """Wait until the page has loaded the session and has no evaluation in flight."""
    deadline = time.monotonic() + timeout
    script = "return !!(window.studio && window.studio.state.result && window.studio.idle())"
    while time.monotonic() < deadline:
        if driver.execute_script(script):
            return
        time.sleep(0.05)
    raise TimeoutError("the studio page did not settle")
