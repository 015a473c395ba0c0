"""Fuzzing the run side: mutated scenarios, sweep options and sweep chunk files (issue 14).

Each case must end, within a time bound, in a result or a located message, never a traceback:

- a scenario file with one value replaced by a hostile one (zero, negative, tiny, huge,
  non-finite, the wrong type, a 400-digit integer) or a hostile name: ``load_scenario`` gives a
  scenario or a :class:`~fuzzyrled.errors.RulesetError` naming the file, and a scenario runs
  (0.05 s, a small right-hand-side budget) to one of the four statuses, or is refused with a
  :class:`~plant.loop.SimulationConfigError`;
- sweep options (samples, seed, chunk size, duration): a plan or a :class:`SweepError`;
- a finished sweep's chunk file with one value replaced: resuming gives the rows of the
  uninterrupted sweep, whatever was changed (a doubtful chunk is run again).

Derandomised, few examples each: the whole file takes well under a minute.
"""

from __future__ import annotations

import contextlib
import json
import math
import signal
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from unittest import mock

import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from fuzzyrled.errors import RulesetError
from plant.loop import SimulationConfigError
from plant.scenario import load_scenario
from plant.sweep import SweepError, SweepPlan, parse_vary, run_sweep

ROOT = Path(__file__).resolve().parent.parent
BASE = yaml.safe_load((ROOT / "plant" / "scenarios" / "no_obstacle.yaml").read_text("utf-8"))
SMOKE = ROOT / "tests" / "data" / "sweep_smoke.yaml"
CASE_SECONDS = 20
"""Time bound of one case [s] (generous: the machine may be loaded; a hang is what it finds)."""

FUZZ = settings(
    max_examples=40,
    derandomize=True,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)

HOSTILE: list[Any] = [
    0, -1, 1e-300, 1e300, 1e12, float("nan"), float("inf"), -float("inf"), "abc", [], {}, None,
    True, 10**400, [1e12, 1e12], [0.0, 0.0], [-1.0, 1.0], "1e-3", 3.5,
]  # fmt: skip


class _TooLong(Exception):
    """A case that ran past its time bound."""


@contextlib.contextmanager
def time_bound(seconds: int) -> Iterator[None]:
    """Raise :class:`_TooLong` in the block after ``seconds`` (SIGALRM, main thread)."""

    def alarm(signum: int, frame: Any) -> None:
        raise _TooLong(f"case ran for more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _leaves(tree: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Paths to every scalar or list of numbers in a YAML tree."""
    if isinstance(tree, dict):
        return [p for k, v in tree.items() for p in _leaves(v, (*path, k))]
    if isinstance(tree, list) and tree and all(isinstance(v, dict) for v in tree):
        return [p for i, v in enumerate(tree) for p in _leaves(v, (*path, i))]
    return [path]


LEAVES = [p for p in _leaves(BASE) if p[0] not in ("description",)]


def _replaced(tree: Any, path: tuple[Any, ...], value: Any) -> Any:
    copy = json.loads(json.dumps(tree))
    node = copy
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return copy


@st.composite
def mutated_scenarios(draw: st.DrawFn) -> str:
    """The text of ``no_obstacle.yaml`` with one or two values (or the name) replaced."""
    tree = BASE
    for _ in range(draw(st.integers(1, 2))):
        path = draw(st.sampled_from(LEAVES))
        value = draw(st.sampled_from(HOSTILE) | st.floats(allow_nan=True) | st.integers())
        tree = _replaced(tree, path, value)
    if draw(st.booleans()):
        tree = _replaced(tree, ("name",), draw(st.sampled_from(["../../x", "/abs", "", " "])))
    return yaml.safe_dump(tree, sort_keys=False)


@FUZZ
@given(text=mutated_scenarios())
def test_a_mutated_scenario_runs_or_is_refused_with_a_located_message(text: str) -> None:
    import plant.runner
    from plant.simulate import simulate

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzzed.yaml"
        path.write_text(text, encoding="utf-8")
        with (
            time_bound(CASE_SECONDS),
            mock.patch.object(plant.runner, "RHS_BUDGET_BASE", 20_000),
        ):
            try:
                spec = load_scenario(path)
            except RulesetError as exc:
                assert str(path) in str(exc)
                event("refused at load")
                return
            try:
                result = simulate(spec, duration=0.05)
            except SimulationConfigError as exc:
                assert str(exc)
                event("refused before the run")
                return
    event(f"ran: {result.status}")
    assert result.status in ("goal", "collision", "timeout", "diverged")
    assert result.status != "diverged" or result.message
    assert all(math.isfinite(t) for t in result.time)


@FUZZ
@given(
    samples=st.sampled_from([0, -1, 1, 2, 10**6, 99999999999, True]) | st.integers(-5, 20),
    seed=st.sampled_from([-1, 0, 2**63, 7]),
    chunk_size=st.sampled_from([0, -3, 1, 5, 10**9]),
    duration=st.sampled_from([None, 0.0, -1.0, float("nan"), float("inf"), 0.02]),
)
def test_sweep_options_give_a_plan_or_a_message(
    samples: int, seed: int, chunk_size: int, duration: float | None
) -> None:
    smoke = load_scenario(SMOKE)
    with time_bound(CASE_SECONDS):
        try:
            plan = SweepPlan.create(
                smoke, vary=parse_vary("payload=0:1", smoke), samples=samples, seed=seed,
                chunk_size=chunk_size, duration=duration,
            )  # fmt: skip
        except SweepError as exc:
            assert str(exc)
            return
    assert 1 <= plan.samples <= 100_000 and plan.chunks >= 1


@pytest.fixture(scope="module")
def finished() -> Iterator[tuple[SweepPlan, Path, list[dict[str, Any]]]]:
    """A finished sweep of two chunks and its rows."""
    smoke = load_scenario(SMOKE)
    plan = SweepPlan.create(
        smoke, vary=parse_vary("payload=0:1", smoke), samples=2, seed=1, chunk_size=1,
        duration=0.02,
    )  # fmt: skip
    with tempfile.TemporaryDirectory() as folder:
        yield plan, Path(folder), run_sweep(plan, folder, workers=1).rows


CHUNK_VALUES: list[Any] = [
    None, True, False, 0, -1, 1.5, float("nan"), "x", [], {}, "timeout", "goal", 10**30,
]


@settings(FUZZ, max_examples=20)
@given(data=st.data())
def test_a_corrupted_chunk_never_changes_the_resumed_results(
    finished: tuple[SweepPlan, Path, list[dict[str, Any]]], data: st.DataObject
) -> None:
    plan, folder, rows = finished
    path = folder / "chunks" / "chunk_0001.json"
    original = path.read_text(encoding="utf-8")
    record = json.loads(original)
    leaves = _leaves(record)
    where = data.draw(st.sampled_from(leaves), label="where")
    value = data.draw(st.sampled_from(CHUNK_VALUES), label="value")
    try:
        text = json.dumps(_replaced(record, where, value))
        if data.draw(st.booleans(), label="cut"):
            text = text[: data.draw(st.integers(0, len(text)), label="at")]
        path.write_text(text, encoding="utf-8")
        with time_bound(CASE_SECONDS):
            again = run_sweep(plan, folder, workers=1, resume=True)
        assert again.rows == rows
    finally:
        path.write_text(original, encoding="utf-8")


@settings(FUZZ, max_examples=200)
@given(name=st.text(max_size=120) | st.sampled_from(["..", "../..", "/", "~", ".", "a/../.."]))
def test_any_scenario_name_gives_one_folder_inside_runs(name: str) -> None:
    from cli._output import RUNS, safe_name

    folder = safe_name(name)
    assert folder and not folder.startswith(".") and len(folder) <= 80
    assert (RUNS / folder).resolve().parent == RUNS.resolve()
