"""Monte Carlo sweeps: the --vary grammar, reproducible draws, batched members, chunks, resume,
schedulers, intervals, report files and the CLI command."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from cli.main import app
from plant.scenario import Scenario, load_scenario
from plant.simulate import simulate, simulate_members
from plant.sweep import (
    Distribution,
    SweepError,
    SweepPlan,
    Vary,
    median_interval,
    parse_vary,
    run_chunk,
    run_sweep,
    summarize,
    wilson_interval,
    write_report,
)

DATA = Path(__file__).parent / "data"
SMOKE = DATA / "sweep_smoke.yaml"
RUNNER = CliRunner()


@pytest.fixture(scope="module")
def smoke() -> Scenario:
    return load_scenario(SMOKE)


def two_obstacles() -> Scenario:
    return Scenario.model_validate(
        {
            "name": "two",
            "arm": {"payload": 0.5},
            "obstacles": [
                {"shape": "disc", "center": (1.9, 1.4), "radius": 0.15, "velocity": (0, -0.3)},
                {"shape": "segment", "start": (2.0, -1.0), "end": (2.5, -1.5)},
            ],
        }
    )


def comparable(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows without what may differ between identical runs (nothing, today: a guard)."""
    return [dict(r) for r in rows]


# --------------------------------------------------------------------------------- grammar


def test_vary_reads_ranges_spreads_percentages_and_fixed_values(smoke: Scenario) -> None:
    items = "payload=0:2, mass=±20%, R=+-10%, L=±1e-4, start.q=±5, obstacle[0].velocity=0.1"
    vary = {v.name: v for v in parse_vary(items, smoke)}
    assert vary["payload"].low == (0.0,) and vary["payload"].high == (2.0,)
    np.testing.assert_allclose(vary["mass"].low, (0.64, 1.84))
    np.testing.assert_allclose(vary["mass"].high, (0.96, 2.76))
    np.testing.assert_allclose(vary["R"].low, (1.44, 1.44))
    np.testing.assert_allclose(vary["R"].high, (1.76, 1.76))
    np.testing.assert_allclose(vary["L"].low, (4.7e-3, 4.7e-3))
    np.testing.assert_allclose(vary["start.q"].low, (-67.0, 13.0))
    np.testing.assert_allclose(vary["start.q"].high, (-57.0, 23.0))
    assert vary["obstacle[0].velocity"].low == vary["obstacle[0].velocity"].high == (0.1, 0.1)
    assert vary["R"].spec == "±10%"


def test_obstacle_names_without_an_index_apply_to_every_obstacle() -> None:
    vary = parse_vary("obstacle.position=±0.1,obstacle[0].velocity=±0.05", two_obstacles())
    assert [v.name for v in vary] == [
        "obstacle[0].position",
        "obstacle[1].position",
        "obstacle[0].velocity",
    ]
    assert vary[1].low == pytest.approx((1.9, -1.1))  # the segment's start


def test_an_unknown_name_lists_the_valid_ones_and_the_nearest(smoke: Scenario) -> None:
    with pytest.raises(SweepError, match=r"unknown parameter 'mas' \(expected one of payload, "
                                         r"mass, R, L.*did you mean 'mass'\?\)"):
        parse_vary("mas=±20%", smoke)


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("mass=±120%", r"gives mass down to -0.46 kg, but mass must stay > 0 kg"),
        ("payload=±1", r"gives payload down to -0.5 kg, but payload must stay >= 0 kg"),
        ("payload=2:0", r"the range 2:0 is empty"),
        ("R=-1:2", r"gives R down to -1 ohm"),
        ("L=±-3%", r"expected a non-negative spread"),
        ("R=abc", r"cannot read 'abc' \(expected LOW:HIGH, ±X, ±X% or a number"),
        ("R=nan:1", r"cannot read 'nan:1'"),
        ("obstacle[3].velocity=±0.1", r"no obstacle 3 in scenario 'sweep_smoke' \(expected an "
                                      r"index 0\.\.0\)"),
        ("payload", r"expected NAME=SPEC"),
    ],
)
def test_impossible_or_unreadable_items_are_refused(
    smoke: Scenario, item: str, message: str
) -> None:
    with pytest.raises(SweepError, match=message):
        parse_vary(item, smoke)


def test_every_problem_is_reported_at_once(smoke: Scenario) -> None:
    with pytest.raises(SweepError) as caught:
        parse_vary("mass=±120%,foo=1,payload=0:1,payload=1:2", smoke)
    lines = str(caught.value).splitlines()
    assert len(lines) == 3 and all(line.startswith("--vary: ") for line in lines)
    assert "payload is varied twice" in lines[2]


def test_obstacle_perturbations_need_obstacles() -> None:
    with pytest.raises(SweepError, match="has no obstacles"):
        parse_vary("obstacle.velocity=±0.1", Scenario(name="empty"))


# --------------------------------------------------------------------------------- draws


@settings(max_examples=60, deadline=None)
@given(
    low=st.floats(0.0, 5.0),
    width=st.floats(0.0, 5.0),
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 40),
    m=st.integers(1, 40),
)
def test_draws_lie_in_their_range_and_a_longer_sweep_extends_a_shorter_one(
    low: float, width: float, seed: int, n: int, m: int
) -> None:
    vary = Vary("mass", "mass", None, "range", (low, low), (low + width,) * 2, "x")
    values = vary.draw(max(n, m), seed)
    assert values.shape == (max(n, m), 2)
    assert np.all((values >= low) & (values <= low + width))
    np.testing.assert_array_equal(vary.draw(n, seed), values[:n])


def test_a_perturbation_draws_the_same_values_whatever_else_varies(smoke: Scenario) -> None:
    alone = SweepPlan.create(smoke, vary=parse_vary("payload=0:2", smoke), samples=5, seed=7)
    both = SweepPlan.create(
        smoke, vary=parse_vary("mass=±20%,payload=0:2", smoke), samples=5, seed=7
    )
    np.testing.assert_array_equal(alone.values()[:, 0], both.values()[:, 2])
    other_seed = SweepPlan.create(smoke, vary=alone.vary, samples=5, seed=8)
    assert not np.array_equal(alone.values(), other_seed.values())


def test_samples_vary_the_true_plant_and_keep_the_controllers_belief(smoke: Scenario) -> None:
    plan = SweepPlan.create(
        smoke, vary=parse_vary("payload=0:2,mass=±20%,R=±10%,L=±10%", smoke), samples=3, seed=0
    )
    nominal = smoke.build_nominal()
    for i, row in enumerate(plan.values()):
        sample = plan.sample_scenario(i)
        assert sample.name == f"sweep_smoke#{i:04d}"
        assert sample.arm.payload == row[0] and sample.arm.masses == (row[1], row[2])
        assert sample.motors.resistance == (row[3], row[4])
        assert sample.build_nominal() == nominal  # what the controller believes is fixed


def test_a_segment_moves_as_a_whole() -> None:
    base = two_obstacles()
    plan = SweepPlan.create(
        base, vary=parse_vary("obstacle[1].position=±0.3", base), samples=2, seed=0
    )
    moved = plan.sample_scenario(1).obstacles[1]
    dx, dy = moved.start[0] - 2.0, moved.start[1] + 1.0  # type: ignore[union-attr]
    assert moved.end == pytest.approx((2.5 + dx, -1.5 + dy))  # type: ignore[union-attr]


def test_a_plan_survives_its_json_with_the_same_fingerprint(smoke: Scenario) -> None:
    plan = SweepPlan.create(
        smoke, vary=parse_vary("payload=0:2", smoke), samples=9, seed=3, chunk_size=4,
        controller="apf", duration=1.0,
    )
    again = SweepPlan.from_json(plan.to_json())
    assert again.fingerprint() == plan.fingerprint()
    np.testing.assert_array_equal(again.values(), plan.values())
    assert again.scenario.controller.kind == "apf" and plan.chunks == 3
    assert list(plan.chunk_range(2)) == [8]


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"samples": 0}, "samples: expected a whole number from 1 to 100,000"),
        ({"seed": -1}, "seed: expected a whole number >= 0"),
        ({"chunk_size": 0}, "chunk size"),
        ({"duration": -2.0}, "duration"),
        ({"controller": "pid"}, r"unknown controller 'pid' \(expected one of paper"),
    ],
)
def test_bad_plan_options_are_refused(
    smoke: Scenario, options: dict[str, Any], message: str
) -> None:
    kwargs: dict[str, Any] = {"samples": 4, "seed": 0} | options
    with pytest.raises(SweepError, match=message):
        SweepPlan.create(smoke, **kwargs)


# ---------------------------------------------------------------------- batched members


def perturbed(n: int) -> list[Scenario]:
    rng = np.random.default_rng(0)
    out = []
    for i in range(n):
        out.append(
            Scenario.model_validate(
                {
                    "name": f"m{i}",
                    "start": {"q_deg": (-61.5 + 3 * i, 19.5)},
                    "arm": {
                        "model": "uniform_rods",
                        "masses": (0.8 * rng.uniform(0.8, 1.2), 2.3 * rng.uniform(0.8, 1.2)),
                        "payload": rng.uniform(0.0, 2.0),
                    },
                    "motors": {
                        "resistance": tuple(1.6 * rng.uniform(0.9, 1.1, 2)),
                        "inductance": tuple(4.8e-3 * rng.uniform(0.9, 1.1, 2)),
                    },
                    "nominal": {
                        "masses": (0.8, 2.3),
                        "resistance": (1.6, 1.6),
                        "inductance": (4.8e-3, 4.8e-3),
                    },
                    "obstacles": [
                        {"shape": "disc", "center": (2.0, -1.0 + 0.1 * (i % 2)), "radius": 0.2}
                    ],
                }
            )
        )
    return out


def test_members_of_different_plants_give_the_bits_of_their_own_runs() -> None:
    members = [
        m.model_copy(update={"simulation": m.simulation.model_copy(update={"stop_at_goal": False})})
        for m in perturbed(3)
    ]
    together = simulate_members(members, duration=0.15)
    for scenario, result in zip(members, together, strict=True):
        alone = simulate(scenario, duration=0.15)
        assert result.scenario_name == scenario.name
        np.testing.assert_array_equal(result.q, alone.q)
        np.testing.assert_array_equal(result.lyapunov, alone.lyapunov)


def test_members_may_differ_in_any_field() -> None:
    a, b = perturbed(2)
    b = b.model_copy(update={"controller": b.controller.model_copy(update={"kd": (5.0, 5.0)})})
    runs = simulate_members([a, b], duration=0.05)
    assert [r.scenario_name for r in runs] == ["m0", "m1"]
    np.testing.assert_array_equal(runs[1].q, simulate(b, duration=0.05).q)


def test_a_digital_batch_of_different_motors_gives_each_runs_bits() -> None:
    members = [
        Scenario.model_validate(
            {
                "name": f"d{i}",
                "start": {"q_deg": (-61.5, 19.5)},
                "arm": {"payload": p},
                "motors": {"resistance": (r, r), "inductance": (ell, ell)},
                "nominal": {"resistance": (1.6, 1.6), "inductance": (4.8e-3, 4.8e-3)},
                "controller": {"rate": 10000.0, "eps1": 2.0},
            }
        )
        for i, (r, ell, p) in enumerate([(1.6, 4.8e-3, 0.0), (1.8, 5.2e-3, 1.0)])
    ]
    for scenario, together in zip(members, simulate_members(members, duration=0.05), strict=True):
        alone = simulate(scenario, duration=0.05)
        np.testing.assert_array_equal(together.current, alone.current)


# ------------------------------------------------------------------------ running a sweep


def small_plan(smoke: Scenario, **options: Any) -> SweepPlan:
    settings_: dict[str, Any] = {
        "vary": parse_vary("payload=0:1,mass=±20%,R=±10%", smoke),
        "samples": 4,
        "seed": 5,
        "chunk_size": 2,
        "duration": 0.2,
    } | options
    return SweepPlan.create(smoke, **settings_)


def test_every_sample_runs_alone_as_simulate_does(smoke: Scenario) -> None:
    plan = small_plan(smoke, duration=0.3)
    record = run_chunk(plan.to_json(), 1)
    assert [r["index"] for r in record["rows"]] == [2, 3]
    assert {r["batch_size"] for r in record["rows"]} == {1}
    for row in record["rows"]:
        alone = simulate(plan.sample_scenario(row["index"]), duration=0.3).metrics
        assert row["status"] == alone.status
        assert row["final_error_deg"] == max(map(abs, alone.final_error_deg))
        assert row["rhs_calls"] == alone.rhs_calls
        assert row["payload"] == plan.values()[row["index"], 0]


def test_the_chunk_size_does_not_change_a_sample(smoke: Scenario) -> None:
    one = run_sweep(small_plan(smoke, chunk_size=1, duration=0.1), workers=1).rows
    four = run_sweep(small_plan(smoke, chunk_size=4, duration=0.1), workers=1).rows
    keep = ("status", "final_error_deg", "min_clearance_m", "rhs_calls", "peak_voltage_V")
    assert [[r[k] for k in keep] for r in one] == [[r[k] for k in keep] for r in four]


def test_results_are_the_same_in_this_process_and_in_a_pool(smoke: Scenario) -> None:
    plan = small_plan(smoke)
    here = run_sweep(plan, workers=1)
    pool = run_sweep(plan, workers=2)
    assert comparable(pool.rows) == comparable(here.rows)
    assert [r["index"] for r in here.rows] == [0, 1, 2, 3]


def test_results_are_the_same_on_a_dask_local_cluster(smoke: Scenario) -> None:
    pytest.importorskip(
        "distributed", reason="dask.distributed is an optional extra: fuzzyrled[distributed]"
    )
    plan = small_plan(smoke, duration=0.1)
    here = run_sweep(plan, workers=1)
    seen: list[tuple[int, int]] = []
    dask = run_sweep(plan, workers=2, scheduler="local", progress=lambda d, n: seen.append((d, n)))
    assert comparable(dask.rows) == comparable(here.rows)
    assert seen == [(1, 2), (2, 2)]


@pytest.mark.parametrize("workers", [1, 2])
def test_progress_is_reported_per_sample_not_per_chunk(smoke: Scenario, workers: int) -> None:
    plan = small_plan(smoke, duration=0.05)
    samples: list[tuple[int, int]] = []
    chunks: list[tuple[int, int]] = []
    run_sweep(
        plan, workers=workers, progress=lambda d, n: chunks.append((d, n)),
        sample_progress=lambda d, n: samples.append((d, n)),
    )
    n = plan.samples
    assert n > plan.chunks  # several samples per chunk
    assert samples == [(k, n) for k in range(1, n + 1)]  # one call per sample, in order of count
    assert chunks == [(k, plan.chunks) for k in range(1, plan.chunks + 1)]


def test_sample_progress_true_draws_a_bar_and_gives_the_same_rows(smoke: Scenario) -> None:
    plan = small_plan(smoke, duration=0.05)
    with_bar = run_sweep(plan, workers=1, sample_progress=True)
    assert comparable(with_bar.rows) == comparable(run_sweep(plan, workers=1).rows)


def test_an_interrupted_sweep_resumes_from_the_chunks_written(
    smoke: Scenario, tmp_path: Path
) -> None:
    plan = small_plan(smoke, duration=0.1)
    first = run_sweep(plan, tmp_path, workers=1)
    kept, lost = first.chunk_files
    stamp = kept.stat().st_mtime_ns
    lost.unlink()  # as if the run had stopped after chunk 0
    progress: list[tuple[int, int]] = []
    samples: list[int] = []
    again = run_sweep(
        plan, tmp_path, workers=1, resume=True, progress=lambda d, n: progress.append((d, n)),
        sample_progress=lambda d, n: samples.append(d),
    )
    assert again.resumed == 1 and progress == [(1, 2), (2, 2)]
    per_chunk = plan.samples // plan.chunks
    assert samples[0] == per_chunk and samples[-1] == plan.samples  # resumed ones count first
    assert kept.stat().st_mtime_ns == stamp and lost.exists()
    assert again.rows == first.rows


def test_an_output_folder_of_another_sweep_is_refused(smoke: Scenario, tmp_path: Path) -> None:
    plan = small_plan(smoke, samples=2, duration=0.05)
    run_sweep(plan, tmp_path, workers=1)
    with pytest.raises(SweepError, match="already holds a sweep; pass --resume"):
        run_sweep(plan, tmp_path, workers=1)
    other = small_plan(smoke, samples=2, duration=0.05, seed=6)
    with pytest.raises(SweepError, match=r"holds a different sweep \(it differs in seed\)"):
        run_sweep(other, tmp_path, workers=1, resume=True)


def test_a_sample_whose_run_raises_is_reported_and_the_others_go_on(
    smoke: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    import plant.simulate

    original = plant.simulate.simulate_members

    def flaky(scenarios: list[Scenario], **kwargs: Any) -> Any:
        if any(s.name.endswith("#0001") for s in scenarios):
            raise RuntimeError("boom")
        return original(scenarios, **kwargs)

    monkeypatch.setattr(plant.simulate, "simulate_members", flaky)
    rows = run_sweep(small_plan(smoke, duration=0.05), workers=1).rows
    assert [r["status"] for r in rows] == ["timeout", "error", "timeout", "timeout"]
    assert rows[1]["message"] == "RuntimeError: boom" and rows[1]["min_clearance_m"] is None
    summary = summarize(run_sweep(small_plan(smoke, duration=0.05), workers=1))
    assert summary["statuses"]["error"] == 1 and summary["success"]["n"] == 3


# ------------------------------------------------------------------------------ statistics


def test_wilson_interval_matches_its_closed_forms_at_the_ends() -> None:
    z2 = 1.959963984540054**2
    none = wilson_interval(0, 10)
    assert none.low == 0.0 and none.high == pytest.approx(z2 / (10 + z2))
    every = wilson_interval(10, 10)
    assert every.low == pytest.approx(10 / (10 + z2)) and every.high == pytest.approx(1.0)
    half = wilson_interval(5, 10)  # tabulated: [0.2366, 0.7634]
    assert (half.low, half.high) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(0, 0).rate is None


@settings(max_examples=200, deadline=None)
@given(n=st.integers(1, 500), data=st.data())
def test_wilson_interval_holds_the_estimate_inside_zero_and_one(n: int, data: Any) -> None:
    k = data.draw(st.integers(0, n))
    r = wilson_interval(k, n)
    assert r.low is not None and r.high is not None and r.rate is not None
    assert 0.0 <= r.low <= r.rate <= r.high <= 1.0


def test_median_interval_uses_the_tabulated_ranks() -> None:
    assert median_interval(np.arange(1.0, 21.0)) == (6.0, 15.0)  # n = 20: ranks 6, 15
    assert median_interval(np.arange(1.0, 11.0)) == (2.0, 9.0)  # n = 10: ranks 2, 9
    assert median_interval([1.0, 2.0, 3.0, 4.0, 5.0]) == (None, None)  # 2 / 2^5 > 5 %
    assert median_interval(np.arange(6.0)) == (0.0, 5.0)


def test_median_interval_covers_the_true_median_at_least_95_percent_of_the_time() -> None:
    rng = np.random.default_rng(0)
    hits = 0
    for _ in range(2000):
        low, high = median_interval(rng.exponential(1.0, 30))
        assert low is not None and high is not None
        hits += low <= math.log(2.0) <= high
    assert hits / 2000 >= 0.94  # exact coverage for n = 30 is 95.7 %


def test_distribution_leaves_out_missing_values() -> None:
    d = Distribution.of([None, 4.0, math.inf, 1.0, 2.0, 3.0])
    assert (d.n, d.median, d.min, d.max) == (4, 2.5, 1.0, 4.0)
    assert Distribution.of([None]).median is None


# ------------------------------------------------------------------------ files and the CLI


def test_the_report_files_load_back(smoke: Scenario, tmp_path: Path) -> None:
    result = run_sweep(small_plan(smoke, duration=0.05), workers=1)
    files = write_report(result, tmp_path)
    assert [f.name for f in files] == [  # the disc's speed is the same in every sample
        "samples.csv", "samples.json", "summary.json", "histograms.png", "clearance_vs_payload.png"
    ]
    with (tmp_path / "samples.csv").open(encoding="utf-8") as handle:
        table = list(csv.DictReader(handle))
    assert [int(r["index"]) for r in table] == [0, 1, 2, 3]
    assert float(table[2]["mass[1]"]) == pytest.approx(result.rows[2]["mass[1]"])
    assert json.loads((tmp_path / "samples.json").read_text())[3] == result.rows[3]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["success"]["n"] == 4 and summary["vary"][0] == "payload=0:1"
    for png in files[3:]:
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000


def test_cli_sweep_runs_and_writes_its_results(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    args = ["sweep", str(SMOKE), "--samples", "3", "--seed", "2", "--vary", "payload=0:1",
            "--vary", "R=±10%", "--duration", "0.05", "--workers", "1", "--out", str(out)]
    result = RUNNER.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "success" in result.stdout and "payload=0:1, R=±10%" in result.stdout
    assert (out / "chunks" / "chunk_0000.json").exists() and (out / "summary.json").exists()
    again = RUNNER.invoke(app, [*args, "--resume", "--json", "--no-plots"])
    assert again.exit_code == 0, again.output
    assert json.loads(again.stdout)["samples"] == 3


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--vary", "mas=±20%"], "did you mean 'mass'"),
        (["--vary", "mass=±120%"], "must stay > 0"),
        (["--controller", "pid"], "unknown controller 'pid'"),
        (["--scheduler", "bogus"], "expected 'local' or the address of a Dask scheduler"),
        (["--samples", "0"], "samples: expected a whole number from 1 to 100,000"),
    ],
)
def test_cli_bad_inputs_exit_1_before_anything_runs(
    tmp_path: Path, extra: list[str], message: str
) -> None:
    out = tmp_path / "never"
    result = RUNNER.invoke(app, ["sweep", str(SMOKE), "--out", str(out), *extra])
    assert result.exit_code == 1, result.output
    assert message in result.output and "Traceback" not in result.output
    assert not (out / "chunks").exists()


def test_cli_an_invalid_scenario_exits_1(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\narm: {masses: [0.8, -1]}\n", encoding="utf-8")
    result = RUNNER.invoke(app, ["sweep", str(bad), "--samples", "2"])
    assert result.exit_code == 1 and "bad.yaml:2" in result.output


def test_cli_resume_needs_an_output_folder() -> None:
    result = RUNNER.invoke(app, ["sweep", str(SMOKE), "--resume"])
    assert result.exit_code == 2 and "--resume: expected --out DIR" in result.output


def test_cli_help_names_obstacle_k_plainly_and_ties_results_to_neither_chunks_nor_workers() -> None:
    result = RUNNER.invoke(app, ["sweep", "--help"], terminal_width=200)
    assert result.exit_code == 0
    text = " ".join(result.output.split())
    assert "obstacle[k].position for obstacle k" in text and "\\[" not in text
    assert "results depend neither on the chunk size nor on --workers" in text
    assert "results depend on it" not in text


def test_cli_ctrl_c_says_how_to_resume_and_exits_130(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import plant.sweep

    def interrupted(*args: Any, **kwargs: Any) -> Any:
        raise KeyboardInterrupt

    monkeypatch.setattr(plant.sweep, "run_sweep", interrupted)
    out = tmp_path / "cut"
    result = RUNNER.invoke(app, ["sweep", str(SMOKE), "--samples", "3", "--out", str(out)])
    assert result.exit_code == 130, result.output
    assert f"interrupted: 0 of 1 chunks are in {out}/chunks; continue with --resume --out {out}" \
        in result.stderr
