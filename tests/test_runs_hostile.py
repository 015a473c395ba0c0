"""Runs, sweeps and writes under hostile input (issue 14, items 2, 5 and 6): one test per bug.

Bounded work (a sweep's N, a digital run's samples, a stiff run's right-hand-side calls), Ctrl-C
and a sweep's stop between two kernel calls, writes only where asked (no replacing without
``--force``, run folders inside ``runs/``, atomic files), sweep chunks checked on resume.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from cli.main import app
from fuzzyrled.io.atomic import replacing, write_text
from plant.scenario import Scenario, load_scenario
from plant.sweep import SweepError, SweepPlan, parse_vary, run_sweep

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "tests" / "data" / "sweep_smoke.yaml"
RUNNER = CliRunner()


def stiff() -> Scenario:
    """A loop the solver cannot finish in reasonable time: K_D = 1e12."""
    return Scenario.model_validate({"name": "stiff", "controller": {"kd": [1e12, 1e12]}})


# ------------------------------------------------------------------------ bounded work


def test_a_sweep_of_a_hundred_billion_samples_is_refused_with_the_number() -> None:
    result = RUNNER.invoke(app, ["sweep", "no_obstacle", "--samples", "99999999999"])
    assert result.exit_code == 1
    assert "samples: expected a whole number from 1 to 100,000, got 99999999999" in result.output


def test_a_digital_run_of_too_many_controller_samples_is_refused_before_it_starts() -> None:
    from plant.loop import SimulationConfigError
    from plant.simulate import simulate

    spec = Scenario.model_validate({"name": "fast", "controller": {"rate": 1e9}})
    with pytest.raises(SimulationConfigError, match=r"controller\.rate: .*40,000,000,000 contr"):
        simulate(spec, duration=40.0)


def test_a_stiff_run_stops_as_diverged_when_its_budget_is_spent_naming_the_settings(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import plant.runner
    from plant.simulate import simulate

    monkeypatch.setattr(plant.runner, "RHS_BUDGET_BASE", 20_000)
    monkeypatch.setattr(plant.runner, "RHS_BUDGET_PER_SECOND", 0)
    result = simulate(stiff(), duration=1.0)
    assert result.status == "diverged"
    assert "budget of 20,000 right-hand-side calls" in result.message
    assert "controller.kd" in result.message and "controller.eps1" in result.message
    assert 20_000 < result.metrics.rhs_calls < 20_000 + 40 * plant.runner.STEPS_PER_CALL


def test_the_budget_leaves_room_for_the_paper_case_and_a_1khz_planner() -> None:
    from plant.runner import rhs_budget

    assert rhs_budget(16.8, None) > 100 * 3_957  # the benchmark's calls (simulate.json)
    assert rhs_budget(16.8, 1000.0) > 5 * 114_530


def slow_digital() -> Scenario:
    """A digital run with 4,000,000 controller samples between two outputs."""
    return Scenario.model_validate(
        {"name": "slow", "controller": {"rate": 4e5}, "simulation": {"output_rate": 0.1}}
    )


@pytest.mark.parametrize("make", [stiff, slow_digital], ids=["continuous", "digital"])
def test_a_stop_from_another_thread_ends_a_run_at_its_next_kernel_call(make: Any) -> None:
    from plant.runner import Cancelled
    from plant.simulate import simulate_members

    stop = threading.Event()
    raised: list[BaseException] = []
    spec = make()
    simulate_members([spec], duration=1e-3)  # the kernels compiled or loaded before the clock

    def run() -> None:
        try:
            simulate_members([spec], duration=40.0, stop=stop)
        except Cancelled as exc:
            raised.append(exc)

    worker = threading.Thread(target=run)
    worker.start()
    time.sleep(0.5)
    stop.set()
    worker.join(timeout=20)  # a guard: without the stop the run takes about a minute
    assert not worker.is_alive() and len(raised) == 1


_DRIVER = """
import sys
from plant.scenario import Scenario
from plant.simulate import simulate
spec = Scenario.model_validate({"name": "stiff", "controller": {"kd": [1e12, 1e12]}})
try:
    simulate(spec, duration=5.0, progress=lambda t: print("running", flush=True))
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(130)
"""


def test_ctrl_c_stops_a_stiff_run() -> None:
    child = subprocess.Popen(
        [sys.executable, "-c", _DRIVER], cwd=ROOT, stdout=subprocess.PIPE, text=True
    )
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "running"
        child.send_signal(signal.SIGINT)
        out, _ = child.communicate(timeout=20)  # a guard: the run alone takes about a minute
    finally:
        child.kill()
    assert child.returncode == 130 and "interrupted" in out


def test_a_killed_sweep_leaves_no_worker_behind(tmp_path: Path) -> None:
    """The sweep's workers are threads of its process (or Dask's, which watch their parent)."""
    spec = tmp_path / "stiff.yaml"
    spec.write_text("name: stiff\ncontroller: {kd: [1.0e+12, 1.0e+12]}\n", encoding="utf-8")
    child = subprocess.Popen(
        [sys.executable, "-m", "cli.main", "sweep", str(spec), "--samples", "8",
         "--chunk-size", "1", "--workers", "2", "--no-plots", "--duration", "30",
         "--out", str(tmp_path / "sweep")],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not (tmp_path / "sweep" / "plan.json").exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        children = _children(child.pid)
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=10)
    finally:
        child.kill()
    deadline = time.monotonic() + 10
    while any(_alive(pid) for pid in children) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [pid for pid in children if _alive(pid)]


def _children(pid: int) -> list[int]:
    """Processes whose parent is ``pid`` (Linux ``/proc``)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


# ------------------------------------------------------------------------ writes


def test_a_scenario_name_cannot_lead_the_run_folder_out_of_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "work").mkdir()
    monkeypatch.chdir(tmp_path / "work")
    for name in ("../../ESCAPED", "/tmp/abs", ".hidden", "..", "a\\b"):
        spec = tmp_path / "s.yaml"
        spec.write_text(f"name: {json.dumps(name)}\n", encoding="utf-8")
        result = RUNNER.invoke(
            app, ["simulate", str(spec), "--duration", "0.02", "--no-figures", "--json"]
        )
        assert result.exit_code == 3, result.output  # 3: ran and wrote, the goal not reached
    runs = tmp_path / "work" / "runs"
    made = sorted(p.name for p in runs.iterdir())
    assert len(made) == 5 and all(not n.startswith(".") and "/" not in n for n in made)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml", "work"]
    assert sorted(made)[0].startswith("ESCAPED-")


def test_safe_names_keep_ordinary_names() -> None:
    from cli._output import safe_name

    assert safe_name("paper_case1") == "paper_case1"
    assert safe_name("../../ESCAPED") == "ESCAPED"
    assert safe_name("/etc/passwd") == "etc_passwd"
    assert safe_name("..") == "run" and safe_name("") == "run"


def test_simulate_does_not_replace_files_in_an_existing_folder_without_force(
    tmp_path: Path,
) -> None:
    (tmp_path / "result.csv").write_text("mine\n", encoding="utf-8")
    args = ["simulate", "--duration", "0.02", "--no-figures", "--out", str(tmp_path)]
    refused = RUNNER.invoke(app, args)
    assert refused.exit_code == 2
    assert "result.csv: exists; not replaced (pass --force" in refused.output
    assert (tmp_path / "result.csv").read_text(encoding="utf-8") == "mine\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.csv"]
    forced = RUNNER.invoke(app, [*args, "--force"])
    assert forced.exit_code == 3, forced.output  # 3: written, the goal not reached in 0.02 s
    assert (tmp_path / "result.csv").read_text(encoding="utf-8").startswith("t,q1,q2")


def test_sweep_does_not_write_into_a_folder_of_other_files_without_a_plan(
    tmp_path: Path,
) -> None:
    (tmp_path / "summary.json").write_text("{}", encoding="utf-8")
    result = RUNNER.invoke(
        app, ["sweep", str(SMOKE), "--samples", "1", "--duration", "0.02", "--no-plots",
              "--out", str(tmp_path)],
    )  # fmt: skip
    assert result.exit_code == 2 and "summary.json: exists; not replaced" in result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]


@pytest.mark.parametrize(
    "args",
    [
        ["schema"],
        ["eval", "rled_avoidance", "--csv", "{csv}"],
        ["plot", "rled_avoidance", "--dpi", "20"],
        ["show", "rled_avoidance", "--plot", "--dpi", "20"],
        ["eval", "rled_avoidance", "--at", "d=0.5,e=0", "--plot", "--dpi", "20"],
    ],
    ids=["schema", "eval", "plot", "show", "eval-plot"],
)
def test_commands_refuse_to_replace_an_existing_output_without_force(
    tmp_path: Path, args: list[str]
) -> None:
    batch = tmp_path / "in.csv"
    batch.write_text("d,e\n0.5,0\n", encoding="utf-8")
    target = tmp_path / ("out.png" if "--dpi" in args else "out.txt")
    target.write_text("mine\n", encoding="utf-8")
    argv = [a.replace("{csv}", str(batch)) for a in args]
    argv += ["--out", str(tmp_path if args[0] == "plot" else target)]
    if args[0] == "plot":
        target = tmp_path / "rled_avoidance_variables.png"
        target.write_text("mine\n", encoding="utf-8")
    refused = RUNNER.invoke(app, argv)
    assert refused.exit_code == 2, refused.output
    assert f"{target}: exists; not replaced" in refused.output
    assert target.read_text(encoding="utf-8") == "mine\n"
    forced = RUNNER.invoke(app, [*argv, "--force"])
    assert forced.exit_code == 0, forced.output
    assert target.read_bytes() != b"mine\n"


def test_an_atomic_write_that_fails_leaves_the_target_and_names_it(tmp_path: Path) -> None:
    target = tmp_path / "t.txt"
    target.write_text("old\n", encoding="utf-8")
    with pytest.raises(OSError, match="No space left") as caught, replacing(target) as handle:
        handle.write("new, half")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    assert caught.value.filename == str(target)
    assert target.read_text(encoding="utf-8") == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["t.txt"]  # no temporary file left
    write_text(target, "new\n")
    assert target.read_text(encoding="utf-8") == "new\n"


@pytest.mark.parametrize("command", ["convert", "new"])
def test_convert_and_new_with_force_are_atomic_on_a_full_disk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, command: str
) -> None:
    target = tmp_path / "r.yaml"
    target.write_text("name: old\n", encoding="utf-8")

    def full(fd: int) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    argv = (
        ["convert", "rled_avoidance", str(target), "--force"]
        if command == "convert"
        else ["new", str(target), "--inputs", "x:3", "--outputs", "y:3", "--force"]
    )
    result = RUNNER.invoke(app, argv)
    assert result.exit_code == 1
    assert f"{target}: cannot write it (No space left on device); left as it was" in result.output
    assert target.read_text(encoding="utf-8") == "name: old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["r.yaml"]


def test_eval_of_a_csv_batch_streams_in_chunks_with_the_same_rows(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import cli.ruleset_cmds

    batch = tmp_path / "in.csv"
    lines = ["d,e"] + [f"{0.1 * i:.3f},{0.05 * i - 1:.3f}" for i in range(11)]
    batch.write_text("\n".join(lines) + "\n\n", encoding="utf-8")
    whole = RUNNER.invoke(app, ["eval", "rled_avoidance", "--csv", str(batch)])
    whole_json = RUNNER.invoke(app, ["eval", "rled_avoidance", "--csv", str(batch), "--json"])
    monkeypatch.setattr(cli.ruleset_cmds, "CSV_CHUNK", 3)
    parts = RUNNER.invoke(app, ["eval", "rled_avoidance", "--csv", str(batch)])
    parts_json = RUNNER.invoke(app, ["eval", "rled_avoidance", "--csv", str(batch), "--json"])
    assert whole.exit_code == parts.exit_code == 0, parts.output
    assert parts.stdout == whole.stdout and len(parts.stdout.splitlines()) == 12
    records = json.loads(parts_json.stdout)
    assert records == json.loads(whole_json.stdout) and len(records) == 11
    assert records[3]["d"] == pytest.approx(0.3) and set(records[3]) == {"d", "e", "F"}
    assert parts_json.stdout.startswith("[\n  {\n    \"d\": 0.0,")


def test_eval_csv_errors_name_the_line_even_after_the_first_chunk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import cli.ruleset_cmds

    monkeypatch.setattr(cli.ruleset_cmds, "CSV_CHUNK", 2)
    batch = tmp_path / "in.csv"
    batch.write_bytes(b"d,e\n0.1,0\n0.2,0\n0.3,0\n0.4,\x96\n")
    out = tmp_path / "out.csv"
    result = RUNNER.invoke(app, ["eval", "rled_avoidance", "--csv", str(batch), "--out", str(out)])
    assert result.exit_code == 1
    assert f"{batch}:5: expected UTF-8 text, got the byte 0x96" in result.output
    assert not out.exists()  # nothing half written


def test_eval_refuses_a_fifo_as_its_csv_at_once(tmp_path: Path) -> None:
    fifo = tmp_path / "in.csv"
    os.mkfifo(fifo)
    child = subprocess.run(
        [sys.executable, "-m", "cli.main", "eval", "rled_avoidance", "--csv", str(fifo)],
        cwd=ROOT, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert child.returncode == 1 and "not a regular file" in child.stderr


# ------------------------------------------------------------------------ sweep chunks


@pytest.fixture
def written(tmp_path: Path) -> tuple[SweepPlan, Path, list[dict[str, Any]]]:
    """A finished two-chunk sweep in ``tmp_path`` and its rows."""
    smoke = load_scenario(SMOKE)
    plan = SweepPlan.create(
        smoke, vary=parse_vary("payload=0:1", smoke), samples=2, seed=3, chunk_size=1,
        duration=0.02,
    )  # fmt: skip
    return plan, tmp_path, run_sweep(plan, tmp_path, workers=1).rows


def _edit(path: Path, change: Any) -> None:
    record = json.loads(path.read_text(encoding="utf-8"))
    change(record)
    path.write_text(json.dumps(record), encoding="utf-8")


def _flip(record: dict[str, Any]) -> None:
    record["rows"][0]["success"] = not record["rows"][0]["success"]


def _nan(record: dict[str, Any]) -> None:
    record["rows"][0]["min_clearance_m"] = float("nan")


def _copy_of_chunk_0(record: dict[str, Any]) -> None:
    record["chunk"] = 1  # a copy of chunk 0 that claims to be chunk 1


def _not_a_record(record: dict[str, Any]) -> None:
    record.clear()
    record["rows"] = "x"


@pytest.mark.parametrize(
    ("change", "copy", "why"),
    [
        (_flip, False, "do not match their checksum"),
        (_nan, False, "hold a number JSON cannot carry"),
        (None, True, "holds chunk 0, not chunk 1"),
        (_copy_of_chunk_0, True, "row of sample 1: names sample 0 of chunk 0"),
        (_not_a_record, False, "written for another plan"),
    ],
    ids=["flipped-success", "nan-clearance", "copied", "copied-renumbered", "garbage"],
)
def test_resume_reruns_a_chunk_whose_file_is_not_what_was_written(
    written: tuple[SweepPlan, Path, list[dict[str, Any]]], change: Any, copy: bool, why: str
) -> None:
    plan, folder, rows = written
    chunk1 = folder / "chunks" / "chunk_0001.json"
    if copy:
        shutil.copy(folder / "chunks" / "chunk_0000.json", chunk1)
    if change is not None:
        _edit(chunk1, change)
    again = run_sweep(plan, folder, workers=1, resume=True)
    assert again.resumed == 1 and again.rows == rows
    assert len(again.notes) == 1 and why in again.notes[0] and "chunk_0001.json" in again.notes[0]


def test_a_resumed_chunk_is_trusted_only_with_the_checksum_written_by_the_run(
    written: tuple[SweepPlan, Path, list[dict[str, Any]]],
) -> None:
    plan, folder, rows = written
    again = run_sweep(plan, folder, workers=1, resume=True)
    assert again.resumed == 2 and again.notes == [] and again.rows == rows
    record = json.loads((folder / "chunks" / "chunk_0000.json").read_text(encoding="utf-8"))
    assert record["fingerprint"] == plan.fingerprint() and len(record["rows_sha256"]) == 64


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[]", "expected a JSON object, got list"),
        ('{"format": "fuzzyrled-sweep/1"}', "scenario: missing"),
        ("{", "not JSON"),
        ('{"format": "fuzzyrled-sweep/1", "scenario": {"name": 3}}', "scenario.name"),
    ],
)
def test_a_corrupted_plan_file_is_a_located_message(
    written: tuple[SweepPlan, Path, list[dict[str, Any]]], text: str, message: str
) -> None:
    plan, folder, _ = written
    (folder / "plan.json").write_text(text, encoding="utf-8")
    with pytest.raises(SweepError, match="not a readable sweep plan") as caught:
        run_sweep(plan, folder, workers=1, resume=True)
    assert str(folder / "plan.json") in str(caught.value) and message in str(caught.value)


def test_a_plan_whose_fields_have_the_wrong_types_names_the_field(
    written: tuple[SweepPlan, Path, list[dict[str, Any]]],
) -> None:
    plan, _, _ = written
    doc = json.loads(plan.to_json())
    for key, value, message in (
        ("samples", "8", "samples: expected int"),
        ("vary", [{"name": "x"}], "vary[0].low: missing"),
        ("seed", True, "seed: expected int"),
    ):
        bad = doc | {key: value}
        with pytest.raises(SweepError, match=message.replace("[", r"\[").replace("]", r"\]")):
            SweepPlan.from_json(json.dumps(bad))
