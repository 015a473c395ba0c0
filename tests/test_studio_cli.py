"""``fuzzyrled studio``: its messages, and a real server that Ctrl-C stops cleanly."""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app
from cli.studio_cmds import _is_loopback

ROOT = Path(__file__).resolve().parents[1]


def test_a_missing_file_names_the_builtins(tmp_path):
    result = CliRunner().invoke(app, ["studio", str(tmp_path / "nope.yaml"), "--no-browser"])
    assert result.exit_code == 1
    assert "no such file, and no built-in ruleset of that name (new, " in result.stderr
    assert "rled_avoidance" in result.stderr


def test_without_the_web_framework_it_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "uvicorn", None)  # importing it raises ImportError
    result = CliRunner().invoke(app, ["studio", "new", "--no-browser"])
    assert result.exit_code == 2
    assert 'pip install "fuzzyrled[studio]"' in result.stderr


def test_a_builtin_whose_copy_exists_is_not_overwritten(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "tipper.yaml").write_text("name: mine\n", encoding="utf-8")
    result = CliRunner().invoke(app, ["studio", "tipper", "--no-browser"])
    assert result.exit_code == 1
    assert "exists already: open it with `fuzzyrled studio" in result.stderr


@pytest.mark.parametrize(
    ("host", "loopback"),
    [
        ("127.0.0.1", True),
        ("localhost", True),
        ("::1", True),
        ("0.0.0.0", False),
        ("10.1.2.3", False),
    ],
)
def test_only_loopback_addresses_count_as_this_machine(host, loopback):
    assert _is_loopback(host) is loopback


def test_the_server_prints_its_url_refuses_strangers_and_stops_on_ctrl_c(tmp_path):
    pytest.importorskip("uvicorn")
    shutil.copy(ROOT / "rulesets" / "rled_avoidance.yaml", tmp_path)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    process = subprocess.Popen(
        [sys.executable, "-m", "cli.main", "studio", "rled_avoidance.yaml", "--no-browser"],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert process.stdout is not None
        lines = [process.stdout.readline() for _ in range(3)]
        url = re.search(r"http://127\.0\.0\.1:\d+/\?token=\S+", lines[1])
        assert url is not None, lines
        base, token = url.group(0).split("?token=")
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(base + "api/session", timeout=30)
        assert refused.value.code == 401
        request = urllib.request.Request(base + "api/session", headers={"X-Studio-Token": token})
        with urllib.request.urlopen(request, timeout=30) as response:
            assert json.load(response)["format"] == "yaml"
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, err
    assert "fuzzyrled studio: stopped" in out
    assert "Traceback" not in err
