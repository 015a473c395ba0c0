"""``fuzzyrled bench``: how fast this installation evaluates the paper's ruleset and closed loop.

Only our own numbers (the side-by-side comparison with pyfuzzylite, simpful and scikit-fuzzy is
``benchmarks/bench_engine.py``): batch points per second and single-call times of the compiled
controller and its table kernel (:mod:`fuzzyrled.table`), the cost of one closed-loop
right-hand-side call, and how fast the paper's case simulates against real time
(``benchmarks/bench_simulate.py`` adds the other configurations, batches and sweeps).
"""

import time
from collections.abc import Callable
from functools import partial
from typing import Annotated, Any

import typer

from cli._common import Quiet, progress


def register(app: typer.Typer) -> None:
    """Add this group's commands to ``app``."""
    app.command("bench")(bench)


def _median_time(fn: Callable[[], object], *, inner: int, reps: int) -> float:
    """Median over ``reps`` of the mean wall time of ``inner`` calls [s]."""
    import statistics

    fn()
    samples = []
    for _ in range(reps):
        start = time.perf_counter()
        for _ in range(inner):
            fn()
        samples.append((time.perf_counter() - start) / inner)
    return statistics.median(samples)


def measure(*, quick: bool, stage: Callable[[], None] | None = None) -> dict[str, Any]:
    """Our numbers (see the module docstring); ``quick``: fewer points and repetitions.

    ``stage`` is called as each of the three parts (engine, closed loop, simulation) ends.

    Returns
    -------
    dict
        ``engine`` (points/s and µs per call), ``closed_loop`` (µs per right-hand-side call at
        B = 1 and B = 256, with the planner's force held and evaluated, and the planner's share),
        ``simulation`` (the paper's case: status, simulated and wall time, real-time factor,
        right-hand-side calls, the first run's wall time, which includes loading the kernels)
        and ``machine``.
    """
    import os
    import platform

    import numpy as np

    reps = 3 if quick else 7
    rng = np.random.default_rng(0)
    tick = stage if stage is not None else (lambda: None)
    engine = _engine_numbers(rng, reps=reps, n=100_000 if quick else 1_000_000)
    tick()
    closed_loop = _closed_loop_numbers(rng, calls=400 if quick else 2000)
    tick()
    simulation = _simulation_numbers()
    tick()
    machine = {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
        "cores": os.cpu_count(),
    }
    return {
        "engine": engine,
        "closed_loop": closed_loop,
        "simulation": simulation,
        "machine": machine,
    }


def _engine_numbers(rng: Any, *, reps: int, n: int) -> dict[str, float]:
    """Points per second and single-call times of the paper's ruleset, on ``n`` random points."""
    import numpy as np

    import fuzzyrled
    from fuzzyrled.table import lookup, lookup_batch

    ruleset = fuzzyrled.load_builtin("rled_avoidance")
    ctl = fuzzyrled.compile(ruleset)
    table = ctl.table("F")  # the built-in ruleset has one: its kernel, without the call's checks
    d, e = rng.uniform(-2.8, 2.8, n), rng.uniform(-3.1416, 3.1416, n)
    value, fired = np.empty(n), np.empty(n, dtype=bool)
    small = n // 10
    return {
        "kernel_points_per_s": n
        / _median_time(lambda: lookup_batch(table, d, e, value, fired), inner=1, reps=reps),
        "controller_points_per_s": n
        / _median_time(lambda: ctl({"d": d, "e": e}), inner=1, reps=reps),
        "general_path_points_per_s": small
        / _median_time(
            lambda: ctl.evaluate({"d": d[:small], "e": e[:small]}), inner=1, reps=reps
        ),
        "kernel_single_call_us": 1e6
        * _median_time(lambda: lookup(table, 0.3, -0.2), inner=200, reps=reps),
        "controller_single_call_us": 1e6
        * _median_time(lambda: ctl({"d": 0.3, "e": -0.2}), inner=50, reps=reps),
    }


def _paired_median_times(
    fns: tuple[Callable[[], object], Callable[[], object]], *, calls: int
) -> tuple[float, float]:
    """Median wall time of single calls of two functions, called in turn ``calls`` times [s].

    Alternating the two exposes both to the same load on the machine, and the median of single
    calls ignores the few a busy machine stretches.
    """
    import statistics

    samples: tuple[list[float], list[float]] = ([], [])
    for fn in fns:
        fn()
    for _ in range(calls):
        for fn, times in zip(fns, samples, strict=True):
            start = time.perf_counter()
            fn()
            times.append(time.perf_counter() - start)
    return statistics.median(samples[0]), statistics.median(samples[1])


def _closed_loop_numbers(rng: Any, *, calls: int) -> dict[str, float]:
    """Microseconds per right-hand-side call of the paper's case at B = 1 and 256, and its planner.

    One compiled kernel, :func:`plant.kernels.loop.rates` (the closed-loop rate of B states in one
    call), timed twice: with the planner's force held (plant and controller only) and with the
    planner and its sonar evaluated at every state, as in a continuous run. The planner's cost is
    the difference, so it is never more than the right-hand side that contains it.
    """
    import numpy as np

    from plant import params
    from plant.kernels import loop as k_loop
    from plant.loop import ClosedLoop, initial_state
    from plant.scenario import load_scenario

    scenario = load_scenario("paper_case1")
    loop = ClosedLoop.from_scenario(scenario)
    row = params.row(loop)
    evaluated, held = np.full(2, np.nan), np.array([5.0, -2.0])
    closed_loop: dict[str, float] = {}
    x1 = initial_state(loop, scenario)
    for batch in (1, 256):
        x = np.repeat(x1, batch, axis=0) + rng.normal(0.0, 1e-3, (batch, 8))
        t, out = np.zeros(batch), np.empty((batch, 8))
        without, with_planner = _paired_median_times(
            (
                partial(k_loop.rates, row.dynamics, None, held, t, x, out),
                partial(k_loop.rates, row.dynamics, row, evaluated, t, x, out),
            ),
            calls=calls if batch == 1 else calls // 4,
        )
        closed_loop[f"rate_us_B{batch}"] = 1e6 * with_planner
        closed_loop[f"rate_held_us_B{batch}"] = 1e6 * without
        closed_loop[f"planner_us_B{batch}"] = 1e6 * max(0.0, with_planner - without)
    return closed_loop


def _simulation_numbers() -> dict[str, Any]:
    """Two whole runs of the paper's case (the first one in this process loads the kernels).

    The run is short (about 0.2 s of wall time once loaded), so ``quick`` does not shorten it: a
    shortened run would stop before the goal and time only the first, fastest seconds.
    """
    from plant.scenario import load_scenario
    from plant.simulate import simulate

    scenario = load_scenario("paper_case1")
    first = simulate(scenario)  # in a new process: imports, kernels loaded
    run = simulate(scenario)
    return {
        "scenario": scenario.name,
        "method": scenario.simulation.method,
        "status": run.status,
        "simulated_s": run.metrics.simulated_time_s,
        "wall_s": run.metrics.wall_time_s,
        "realtime_factor": run.metrics.realtime_factor,
        "first_run_wall_s": first.metrics.wall_time_s,
        "rhs_calls": run.metrics.rhs_calls,
    }


def bench(
    quick: Annotated[bool, typer.Option("--quick", help="Fewer points and repetitions.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the numbers as JSON.")] = False,
    quiet: Quiet = False,
) -> None:
    """Time the paper's ruleset and closed loop on this machine (our numbers only)."""
    with progress(3, "bench", unit="parts", quiet=quiet) as bar:
        report = measure(quick=quick, stage=bar.advance)
    if as_json:
        import json

        typer.echo(json.dumps(report, indent=2))
        return
    eng, loop = report["engine"], report["closed_loop"]
    typer.echo("paper ruleset (30 rules, product, weighted average)")
    typer.echo(f"  table kernel        {eng['kernel_points_per_s']:12.4g} points/s"
               f"   {eng['kernel_single_call_us']:8.1f} us per single call")
    typer.echo(f"  controller call     {eng['controller_points_per_s']:12.4g} points/s"
               f"   {eng['controller_single_call_us']:8.1f} us per single call")
    typer.echo(f"  general path        {eng['general_path_points_per_s']:12.4g} points/s")
    typer.echo("closed loop of the paper's case, per call of B states (median of single calls)")
    for batch in (1, 256):
        typer.echo(f"  B = {batch:<4} right-hand side {loop[f'rate_us_B{batch}']:8.1f} us"
                   f" = plant and controller {loop[f'rate_held_us_B{batch}']:7.1f}"
                   f" + planner and sonar {loop[f'planner_us_B{batch}']:7.1f}")
    sim = report["simulation"]
    typer.echo(f"simulation of {sim['scenario']} ({sim['method']}): "
               f"{sim['simulated_s']:.2f} s simulated in {sim['wall_s']:.2f} s, "
               f"{sim['realtime_factor']:.1f}x real time, {sim['rhs_calls']} right-hand-side "
               f"calls ({sim['status']}); first run in this process "
               f"{sim['first_run_wall_s']:.2f} s")
