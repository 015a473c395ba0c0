"""How fast the compiled engine runs, side by side with pyfuzzylite, simpful and scikit-fuzzy.

Usage::

    python benchmarks/bench_engine.py [--quick] [--conformance] [--general-all] [--out FILE.json]

Measured in one run, repetitions interleaved (case A, B, C, A, B, C, ...), medians with the
spread (min and max) of the repetitions:

- batch inference of the paper's ruleset (30 rules, product t-norm, weighted average): points/s
  of our table kernel (:func:`fuzzyrled.table.lookup_batch` into preallocated arrays), of the
  compiled controller's call (which runs it) and of its reference path, of the same table
  corners evaluated by numpy over the whole batch (searchsorted, gathers, the bilinear formula:
  what the numpy paths deleted in issue 12 did, here to show the numba loop beats it), of a
  plain numpy outer-product reference written here, of pyfuzzylite 8.0.6 vectorised, of simpful
  (point by point: it has no batch call) and of scikit-fuzzy's control API (point by point;
  Mamdani only, so the nearest it offers: output terms as narrow triangles at the levels,
  product conjunction, centroid);
- single-point calls of each (µs): the controller, :func:`fuzzyrled.table.lookup` from Python,
  with the ratio of pyfuzzylite's scalar call to ours; and the controller's call at batch sizes
  1 to 10⁶ (one path for every size);
- the one-time costs of the table path, each in a fresh process: the first call with numba's
  on-disk cache empty (compiling the kernels) and with it warm (loading them), besides the
  import of numba itself;
- the general path on conformance-like engines: the Mamdani tipper (built-in ruleset) against
  pyfuzzylite on the same engine, and with ``--conformance`` every example engine of
  pyfuzzylite against pyfuzzylite vectorised (random points over the input ranges);
- with ``--general-all``, every example engine on the rows of its own ``.fld`` file (the inputs
  the conformance suite uses, ``benchmarks/conformance.py``), ours and pyfuzzylite vectorised
  interleaved, medians, and the smallest ratio over the engines;
- memory of a batch of 10 M points (tracemalloc peak, in a subprocess);
- start-up time of ``fuzzyrled --help`` and ``fuzzyrled validate`` (subprocess, median of N),
  with bytecode cached (as Python usually runs) and with none written (``PYTHONDONTWRITEBYTECODE``).

Every peer is checked against ours on the batch (largest difference printed). A peer that is not
installed is reported as missing. Prints a table and writes ``benchmarks/results/engine.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import fuzzyrled
from fuzzyrled.model import Ruleset
from fuzzyrled.rules import simple_conjunction
from fuzzyrled.table import Table, lookup, lookup_batch

HERE = Path(__file__).resolve().parent
Case = Callable[[], object]


# ------------------------------------------------------------------ the paper's system, per peer


def _tables(ruleset: Ruleset) -> tuple[list[tuple[np.ndarray, np.ndarray]], ...]:
    """Breakpoints of every input term, in order (d first, then e)."""
    out = []
    for var in ruleset.inputs.values():
        pts = []
        for term in var.terms.values():
            pl = term.piecewise_linear()
            assert pl is not None
            pts.append(pl)
        out.append(pts)
    return tuple(out)


def _rule_list(ruleset: Ruleset) -> list[tuple[str, str, str]]:
    """(d term, e term, output term) of each rule."""
    rules = []
    for sourced in ruleset.parsed_rules:
        terms = simple_conjunction(sourced.rule)
        assert terms is not None
        rules.append((terms["d"], terms["e"], sourced.rule.consequents[0].term))
    return rules


def _level(term: object) -> float:
    """The value of a constant output term."""
    from fuzzyrled.terms import Constant

    assert isinstance(term, Constant)
    return float(term.value)


def numpy_reference(ruleset: Ruleset) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """A plain numpy evaluation: ``np.interp`` per term, then the outer-product form."""
    d_pts, e_pts = _tables(ruleset)
    d_names, e_names = ruleset.inputs["d"].term_names, ruleset.inputs["e"].term_names
    levels = {k: _level(t) for k, t in ruleset.outputs["F"].terms.items()}
    w = np.zeros((len(d_names), len(e_names)))
    f = np.zeros_like(w)
    for dt, et, out in _rule_list(ruleset):
        i, j = d_names.index(dt), e_names.index(et)
        w[i, j] += 1.0
        f[i, j] += levels[out]

    def evaluate(d: np.ndarray, e: np.ndarray) -> np.ndarray:
        md = np.stack([np.interp(d, xs, ys) for xs, ys in d_pts], axis=-1)
        me = np.stack([np.interp(e, xs, ys) for xs, ys in e_pts], axis=-1)
        num = np.einsum("ni,ij,nj->n", md, f, me)
        den = np.einsum("ni,ij,nj->n", md, w, me)
        out: np.ndarray = num / den
        return out

    return evaluate


def pyfuzzylite_engine(ruleset: Ruleset) -> Any:
    """The same ruleset as a pyfuzzylite engine (through our FLL writer)."""
    import fuzzylite as fl

    from fuzzyrled.io import fll

    return fl.FllImporter().from_string(fll.dumps(ruleset))


def pyfuzzylite_batch(engine: Any, x: np.ndarray) -> np.ndarray:
    engine.input_values = x
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        engine.process()
    return np.asarray(engine.output_values, dtype=float).reshape(len(x), -1)[:, 0]


def simpful_system(ruleset: Ruleset) -> Any:
    """The paper's table in simpful: piecewise-linear sets, crisp outputs, product AND."""
    import simpful as sf  # type: ignore[import-untyped]

    fs = sf.FuzzySystem(operators=["AND_PRODUCT"], show_banner=False, verbose=False)
    for (name, var), pts in zip(ruleset.inputs.items(), _tables(ruleset), strict=True):
        lo, hi = var.range
        sets = []
        for term, (xs, ys) in zip(var.term_names, pts, strict=True):
            points = [[lo, float(ys[0])]]
            for x, y in zip(xs, ys, strict=True):
                if not lo < x < hi:
                    continue
                if x <= points[-1][0]:  # a vertical step: simpful needs increasing x
                    points[-1][0] = x - 1e-9
                points.append([float(x), float(y)])
            points.append([hi, float(ys[-1])])
            sets.append(sf.FuzzySet(points=points, term=term))
        variable = sf.LinguisticVariable(sets, universe_of_discourse=[lo, hi])
        fs.add_linguistic_variable(name, variable)
    for term, level in ruleset.outputs["F"].terms.items():
        fs.set_crisp_output_value(term, _level(level))
    rules = _rule_list(ruleset)
    fs.add_rules([f"IF (d IS {d}) AND (e IS {e}) THEN (F IS {o})" for d, e, o in rules])
    return fs


def simpful_point(fs: Any, d: float, e: float) -> float:
    fs.set_variable("d", d)
    fs.set_variable("e", e)
    return float(fs.Sugeno_inference(["F"])["F"])


def skfuzzy_system(ruleset: Ruleset) -> Any:
    """scikit-fuzzy's control API: the same sets, output levels as narrow triangles, centroid."""
    from skfuzzy import control as ctrl

    variables = {}
    for (name, var), pts in zip(ruleset.inputs.items(), _tables(ruleset), strict=True):
        universe = np.linspace(var.range[0], var.range[1], 561)
        ant = ctrl.Antecedent(universe, name)
        for term, (xs, ys) in zip(var.term_names, pts, strict=True):
            ant[term] = np.interp(universe, xs, ys)
        variables[name] = ant
    out = ctrl.Consequent(np.linspace(-1.0, 1.0, 201), "F", defuzzify_method="centroid")
    for term, level in ruleset.outputs["F"].terms.items():
        v = _level(level)
        out[term] = np.maximum(0.0, 1.0 - np.abs(out.universe - v) / 0.01)
    rules = [
        ctrl.Rule(variables["d"][d] & variables["e"][e], out[o], and_func=np.multiply)
        for d, e, o in _rule_list(ruleset)
    ]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False)


def skfuzzy_point(sim: Any, d: float, e: float) -> float:
    sim.input["d"] = d
    sim.input["e"] = e
    sim.compute()
    return float(sim.output["F"])


# ------------------------------------------------------------------ timing


def interleaved(cases: dict[str, Case], reps: int) -> dict[str, list[float]]:
    """Wall time of each case, ``reps`` times, the cases interleaved (after one warm-up each)."""
    for fn in cases.values():
        fn()
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(reps):
        for name, fn in cases.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return times


def summary(samples: list[float], scale: float = 1.0) -> dict[str, float]:
    """Median, min and max of ``samples * scale``."""
    values = [s * scale for s in samples]
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def _repeat(fn: Callable[[], object], k: int) -> Case:
    def run() -> None:
        for _ in range(k):
            fn()

    return run


def numpy_corners(table: Table) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The table's corners evaluated by numpy over a whole batch (no policies: in-range points).

    Cells by ``searchsorted``, one gather per corner, the bilinear formula on arrays: the work
    the numpy paths deleted in issue 12 did, for the comparison with the numba loop.
    """
    num = np.ascontiguousarray(table.num.reshape(-1, 4).T)  # (4, K): one row per corner
    den = np.ascontiguousarray(table.den.reshape(-1, 4).T)
    n_cols = table.col_origin.shape[0]

    def bilinear(c: np.ndarray, k: np.ndarray, s: np.ndarray, s1: np.ndarray, t: np.ndarray,
                 t1: np.ndarray) -> np.ndarray:
        out: np.ndarray = (c[0].take(k) * t1 + c[1].take(k) * t) * s1
        out += (c[2].take(k) * t1 + c[3].take(k) * t) * s
        return out

    def evaluate(xr: np.ndarray, xc: np.ndarray) -> np.ndarray:
        i = table.row_breakpoints.searchsorted(xr, side="right")
        j = table.col_breakpoints.searchsorted(xc, side="right")
        s = (xr - table.row_origin.take(i)) * table.row_inv_width.take(i)
        t = (xc - table.col_origin.take(j)) * table.col_inv_width.take(j)
        k = i * n_cols + j
        s1, t1 = 1.0 - s, 1.0 - t
        out = bilinear(num, k, s, s1, t, t1)
        out /= bilinear(den, k, s, s1, t, t1)
        return out

    return evaluate


def batch_section(reps: int, n: int, n_slow: int, n_point: int) -> dict[str, Any]:
    ruleset = fuzzyrled.load_builtin("rled_avoidance")
    ctl = fuzzyrled.compile(ruleset)
    table = ctl.table("F")
    rng = np.random.default_rng(0)
    d, e = rng.uniform(-2.8, 2.8, n), rng.uniform(-3.1416, 3.1416, n)
    value, fired = np.empty(n), np.empty(n, dtype=bool)
    sizes: dict[str, int] = {}
    cases: dict[str, Case] = {}
    outputs: dict[str, Callable[[], np.ndarray]] = {}

    def add(name: str, size: int, run: Callable[[], np.ndarray]) -> None:
        sizes[name], cases[name], outputs[name] = size, run, run

    def kernel() -> np.ndarray:
        lookup_batch(table, d, e, value, fired)
        return value

    add("ours: table kernel", n, kernel)
    add("ours: controller call", n, lambda: ctl({"d": d, "e": e})["F"])
    add("ours: reference path", n_slow, lambda: ctl.evaluate({"d": d[:n_slow], "e": e[:n_slow]})
        .outputs["F"])
    corners = numpy_corners(table)
    add("numpy on the table corners", n, lambda: corners(d, e))
    reference = numpy_reference(ruleset)
    add("numpy outer-product reference", n, lambda: reference(d, e))
    missing: dict[str, str] = {}
    try:
        engine = pyfuzzylite_engine(ruleset)
        x_fl = np.stack([d[:n_slow], e[:n_slow]], -1)
        add("pyfuzzylite 8 vectorised", n_slow, lambda: pyfuzzylite_batch(engine, x_fl))
    except ImportError as exc:
        missing["pyfuzzylite"] = str(exc)
    try:
        fs = simpful_system(ruleset)
        add("simpful (per point)", n_point, lambda: np.array(
            [simpful_point(fs, d[i], e[i]) for i in range(n_point)]))
    except ImportError as exc:
        missing["simpful"] = str(exc)
    try:
        sim = skfuzzy_system(ruleset)
        add("scikit-fuzzy ctrl (per point)", n_point, lambda: np.array(
            [skfuzzy_point(sim, d[i], e[i]) for i in range(n_point)]))
    except ImportError as exc:
        missing["scikit-fuzzy"] = str(exc)
    ours = kernel().copy()
    differences = {name: np.abs(run() - ours[: sizes[name]]) for name, run in outputs.items()}
    times = interleaved(cases, reps)
    batch = {
        name: {
            "points": sizes[name],
            **summary([sizes[name] / t for t in ts]),
            "max_abs_difference_vs_kernel": float(differences[name].max()),
            "median_abs_difference_vs_kernel": float(np.median(differences[name])),
        }
        for name, ts in times.items()
    }
    single = single_section(reps, ruleset, ctl, table, reference, missing)
    return {"batch_points_per_s": batch, "single_call_us": single,
            "controller_by_batch_size": sizes_section(reps, ctl, d, e), "missing": missing}


def single_section(
    reps: int, ruleset: Ruleset, ctl: Any, table: Table,
    reference: Callable[[np.ndarray, np.ndarray], np.ndarray], missing: dict[str, str],
) -> dict[str, Any]:
    d1, e1 = np.array([0.3]), np.array([-0.2])
    k = {"fast": 2000, "slow": 30}
    cases: dict[str, tuple[int, Case]] = {
        "ours: table kernel": (k["fast"], lambda: lookup(table, 0.3, -0.2)),
        "ours: controller call": (k["fast"], lambda: ctl({"d": 0.3, "e": -0.2})),
        "numpy outer-product reference": (k["fast"] // 4, lambda: reference(d1, e1)),
    }
    if "pyfuzzylite" not in missing:
        engine = pyfuzzylite_engine(ruleset)

        def fl_point() -> float:
            engine.input_variable("d").value = 0.3
            engine.input_variable("e").value = -0.2
            engine.process()
            return float(np.asarray(engine.output_variable("F").value).reshape(-1)[0])

        cases["pyfuzzylite 8 vectorised"] = (k["slow"], fl_point)
    if "simpful" not in missing:
        fs = simpful_system(ruleset)
        cases["simpful (per point)"] = (k["slow"] * 3, lambda: simpful_point(fs, 0.3, -0.2))
    if "scikit-fuzzy" not in missing:
        sim = skfuzzy_system(ruleset)
        cases["scikit-fuzzy ctrl (per point)"] = (k["slow"], lambda: skfuzzy_point(sim, 0.3, -0.2))
    times = interleaved({n: _repeat(fn, kk) for n, (kk, fn) in cases.items()}, reps)
    return {n: summary(ts, 1e6 / cases[n][0]) for n, ts in times.items()}


def sizes_section(reps: int, ctl: Any, d: np.ndarray, e: np.ndarray) -> dict[str, Any]:
    """The controller's call on batches of 1 to 10⁶ points: µs per call and points/s."""
    out: dict[str, Any] = {}
    for size in (1, 10, 100, 1_000, 10_000, 100_000, 1_000_000):
        if size > d.shape[0]:
            break
        inputs = {"d": d[:size], "e": e[:size]}
        inner = max(1, 20_000 // size)
        times = interleaved({"call": _repeat(lambda inputs=inputs: ctl(inputs), inner)}, reps)
        per_call = statistics.median(times["call"]) / inner
        out[str(size)] = {"us_per_call": 1e6 * per_call, "points_per_s": size / per_call}
    return out


_FIRST_CALL_SCRIPT = """
import json, sys, time
start = time.perf_counter()
import numba
imported = time.perf_counter()
import fuzzyrled
ctl = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))
compiled = time.perf_counter()
ctl({"d": 0.3, "e": -0.2})
first = time.perf_counter()
ctl({"d": 0.3, "e": -0.2})
second = time.perf_counter()
print(json.dumps({"import_numba_s": imported - start, "compile_s": compiled - imported,
                  "first_call_s": first - compiled, "second_call_s": second - first}))
"""


def first_call_section() -> dict[str, Any]:
    """One-time costs of the table path in fresh processes: numba's cache empty, then warm.

    ``compile_s`` is :func:`fuzzyrled.compile` (builds the tables, imports the kernels' module),
    ``first_call_s`` the first evaluation (with the cache empty: numba compiling the kernels;
    warm: loading them from disk).
    """
    cache = tempfile.mkdtemp(prefix="fuzzyrled-numba-")
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    out: dict[str, Any] = {}
    try:
        for label in ("cache empty", "cache warm"):
            proc = subprocess.run([sys.executable, "-c", _FIRST_CALL_SCRIPT], capture_output=True,
                                  text=True, check=False, env=env, cwd=HERE.parent)
            if proc.returncode != 0:
                out[label] = {"error": proc.stderr.strip().splitlines()[-1:]}
                continue
            out[label] = json.loads(proc.stdout.strip().splitlines()[-1])
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    return out


# ------------------------------------------------------------------ the general path


def general_section(reps: int, n: int, conformance: bool) -> dict[str, Any]:
    """Ours (general path) vs pyfuzzylite vectorised: the tipper, and optionally all examples."""
    out: dict[str, Any] = {}
    try:
        import fuzzylite  # noqa: F401
    except ImportError as exc:
        return {"missing": str(exc)}
    engines: list[tuple[str, Ruleset, Any]] = []
    tipper = fuzzyrled.load_builtin("tipper")
    engines.append(("tipper (built-in, Mamdani)", tipper, pyfuzzylite_engine(tipper)))
    if conformance:
        import fuzzylite as fl

        sys.path.insert(0, str(HERE))
        from conformance import example_files, examples_root

        from fuzzyrled.io import fll

        for path in example_files():  # named by their path: several share a file name
            name = str(path.relative_to(examples_root()).with_suffix(""))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                engines.append((name, fll.load(path), fl.FllImporter().from_file(path)))
    rng = np.random.default_rng(0)
    for name, ruleset, engine in engines:
        ctl = fuzzyrled.compile(ruleset)
        x = np.stack([rng.uniform(*v.range, n) for v in ruleset.inputs.values()], -1)
        ours, theirs = _contenders(ctl, engine, x)

        try:
            times = interleaved({"ours": ours, "pyfuzzylite": theirs}, reps)
        except Exception as exc:  # noqa: BLE001 - a benchmark row, not a test
            out[name] = {"error": f"{type(exc).__name__}: {exc}"}
            continue
        o, t = statistics.median(times["ours"]), statistics.median(times["pyfuzzylite"])
        out[name] = {"points": n, "ours_points_per_s": n / o, "pyfuzzylite_points_per_s": n / t,
                     "speedup": t / o}
    return out


def general_all_section(reps: int) -> dict[str, Any]:
    """Every example engine on the rows of its ``.fld``: ours against pyfuzzylite vectorised.

    Ours is the call the conformance suite makes (rows as a sequence, NaN let through); the two
    are timed interleaved, ``reps`` times each, and compared by their medians.
    """
    try:
        import fuzzylite as fl
    except ImportError as exc:
        return {"missing": str(exc)}
    sys.path.insert(0, str(HERE))
    from conformance import exact_inputs, example_files, examples_root

    from fuzzyrled.io import fld, fll

    rows: dict[str, Any] = {}
    for path in example_files():
        name = str(path.relative_to(examples_root()).with_suffix(""))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ctl = fuzzyrled.compile(fll.load(path))
            engine = fl.FllImporter().from_file(path)
        data = fld.load(path.with_suffix(".fld"))
        x = exact_inputs(data.values[:, [data.names.index(i) for i in ctl.inputs]])
        ours, theirs = _contenders(ctl, engine, x)

        times = interleaved({"ours": ours, "pyfuzzylite": theirs}, reps)
        o, t = statistics.median(times["ours"]), statistics.median(times["pyfuzzylite"])
        rows[name] = {"points": len(x), "ours_ms": 1e3 * o, "pyfuzzylite_ms": 1e3 * t,
                      "speedup": t / o}
    slowest = min(rows, key=lambda k: rows[k]["speedup"])
    return {"engines": rows, "min_speedup": rows[slowest]["speedup"], "min_engine": slowest}


def _contenders(
    ctl: Any, engine: Any, x: np.ndarray
) -> tuple[Callable[[], None], Callable[[], None]]:
    """Our controller and a fuzzylite engine evaluating the rows ``x (N, inputs)`` as fuzzylite
    does a batch (a time sequence, NaN allowed), warnings silenced."""
    inputs = {k: x[:, i] for i, k in enumerate(ctl.inputs)}

    def ours() -> None:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ctl(inputs, allow_nan=True, sequence=True)

    def theirs() -> None:
        engine.input_values = x
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            engine.process()

    return ours, theirs


# ------------------------------------------------------------------ memory and start-up

_MEMORY_SCRIPT = """
import resource, sys, tracemalloc
import numpy as np
import fuzzyrled
from fuzzyrled.table import lookup_batch
n = int(sys.argv[1]); which = sys.argv[2]
ctl = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))
ctl({"d": 0.0, "e": 0.0})  # kernels loaded
rng = np.random.default_rng(0)
d, e = rng.uniform(-2.8, 2.8, n), rng.uniform(-3.1, 3.1, n)
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
tracemalloc.start()
if which == "kernel":
    value, fired = np.empty(n), np.empty(n, dtype=bool)
    lookup_batch(ctl.table("F"), d, e, value, fired)
else:
    out = ctl({"d": d, "e": e})
peak = tracemalloc.get_traced_memory()[1]
tracemalloc.stop()
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(peak, before * 1024, after * 1024)
"""


def memory_section(n: int) -> dict[str, Any]:
    out: dict[str, Any] = {"points": n, "inputs_bytes": 2 * 8 * n}
    for which in ("kernel", "controller"):
        proc = subprocess.run(
            [sys.executable, "-c", _MEMORY_SCRIPT, str(n), which],
            capture_output=True, text=True, check=False,
        )
        if proc.returncode != 0:
            out[which] = {"error": proc.stderr.strip().splitlines()[-1:]}
            continue
        peak, before, after = (int(v) for v in proc.stdout.split())
        out[which] = {"tracemalloc_peak_bytes": peak, "maxrss_before_bytes": before,
                      "maxrss_after_bytes": after}
    return out


def startup_section(reps: int) -> dict[str, Any]:
    exe = shutil.which("fuzzyrled") or str(Path(sys.executable).parent / "fuzzyrled")
    ruleset = HERE.parent / "rulesets" / "rled_avoidance.yaml"
    commands = {"fuzzyrled --help": [exe, "--help"],
                "fuzzyrled validate": [exe, "validate", str(ruleset)]}
    out: dict[str, Any] = {}
    # as Python usually runs (bytecode cached: a private cache folder, warmed by one run), and
    # with no bytecode written at all (every start compiles our modules: CI's setting)
    cache = tempfile.mkdtemp(prefix="fuzzyrled-pycache-")
    cached = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    cached["PYTHONPYCACHEPREFIX"] = cache
    envs = {"": cached, ", no bytecode": dict(os.environ, PYTHONDONTWRITEBYTECODE="1")}
    try:
        for name, cmd in commands.items():
            subprocess.run(cmd, capture_output=True, check=False, env=cached)  # warm the cache
            samples: dict[str, list[float]] = {label: [] for label in envs}
            for _ in range(reps):  # interleaved
                for label, env in envs.items():
                    start = time.perf_counter()
                    subprocess.run(cmd, capture_output=True, check=False, env=env)
                    samples[label].append(time.perf_counter() - start)
            for label, values in samples.items():
                out[name + label] = summary(values)
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    return out


# ------------------------------------------------------------------ report


def _machine() -> dict[str, Any]:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "platform": platform.platform()}


def print_report(report: dict[str, Any]) -> None:
    m = report["machine"]
    print(f"machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, numpy {m['numpy']}")
    batch = report["paper"]["batch_points_per_s"]
    single = report["paper"]["single_call_us"]
    print(f"\n{'paper ruleset (30 rules)':<32} {'points/s':>12} {'(min..max)':>22} "
          f"{'single call':>12} {'max |diff|':>10} {'median':>8}")
    for name, row in batch.items():
        s = single.get(name, {}).get("median", float("nan"))
        print(f"{name:<32} {row['median']:>12.3g} ({row['min']:9.3g}..{row['max']:9.3g}) "
              f"{s:>10.1f}us {row['max_abs_difference_vs_kernel']:>10.1e} "
              f"{row['median_abs_difference_vs_kernel']:>8.1e}")
    for name, why in report["paper"]["missing"].items():
        print(f"{name:<32} missing: {why}")
    fl_single = single.get("pyfuzzylite 8 vectorised", {}).get("median")
    print(f"\n{'single calls':<36} {'us (median)':>12} {'pyfuzzylite / ours':>19}")
    for name, row in single.items():
        ratio = f"{fl_single / row['median']:>18.0f}x" if fl_single else ""
        print(f"{name:<36} {row['median']:>12.1f} {ratio}")
    fl_batch = batch.get("pyfuzzylite 8 vectorised", {}).get("median")
    if fl_batch:
        for name in ("ours: table kernel", "ours: controller call"):
            ratio = batch[name]["median"] / fl_batch
            print(f"batch: {name} / pyfuzzylite vectorised: {ratio:.0f}x")
        kernel_rate = batch["ours: table kernel"]["median"]
        ratio = kernel_rate / batch["numpy on the table corners"]["median"]
        print(f"batch: table kernel / numpy on the table corners: {ratio:.1f}x")
    print(f"\n{'controller call by batch size':<36} {'us/call':>12} {'points/s':>12}")
    for size, row in report["paper"]["controller_by_batch_size"].items():
        print(f"{size:>36} {row['us_per_call']:>12.1f} {row['points_per_s']:>12.3g}")
    general = report["general"]
    if general:
        print(f"\n{'general path (ours vs pyfuzzylite)':<44} {'ours pts/s':>12} "
              f"{'fuzzylite pts/s':>16} {'speed-up':>9}")
        for name, row in general.items():
            if "speedup" in row:
                print(f"{name:<44} {row['ours_points_per_s']:>12.3g} "
                      f"{row['pyfuzzylite_points_per_s']:>16.3g} {row['speedup']:>8.1f}x")
            else:
                print(f"{name:<44} {row}")
    every = report.get("general_all", {})
    if "engines" in every:
        print(f"\n{'every example engine, .fld rows':<44} {'rows':>5} {'ours ms':>9} "
              f"{'fuzzylite ms':>12} {'speed-up':>9}")
        for name, row in sorted(every["engines"].items(), key=lambda kv: kv[1]["speedup"]):
            print(f"{name:<44} {row['points']:>5} {row['ours_ms']:>9.2f} "
                  f"{row['pyfuzzylite_ms']:>12.2f} {row['speedup']:>8.2f}x")
        print(f"smallest speed-up {every['min_speedup']:.2f}x ({every['min_engine']})")
    elif every:
        print(f"\nevery example engine: {every}")
    mem = report["memory"]
    for which in ("kernel", "controller"):
        row = mem.get(which, {})
        if "tracemalloc_peak_bytes" in row:
            print(f"\nmemory, {mem['points']:,} points, {which}: tracemalloc peak "
                  f"{row['tracemalloc_peak_bytes'] / 2**20:.0f} MiB, max RSS "
                  f"{row['maxrss_after_bytes'] / 2**20:.0f} MiB (inputs "
                  f"{mem['inputs_bytes'] / 2**20:.0f} MiB)", end="")
    print()
    for label, row in report["first_call"].items():
        if "first_call_s" in row:
            print(f"table path, fresh process, numba {label}: import numba "
                  f"{row['import_numba_s']:.2f} s, compile {row['compile_s']:.2f} s, "
                  f"first call {row['first_call_s']:.3f} s, "
                  f"second {1e6 * row['second_call_s']:.0f} us")
        else:
            print(f"table path, numba {label}: {row}")
    for name, row in report["startup_s"].items():
        print(f"start-up {name:<34} {row['median']:.3f} s (min {row['min']:.3f}, max "
              f"{row['max']:.3f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer points and repetitions")
    parser.add_argument("--conformance", action="store_true",
                        help="also time every pyfuzzylite example engine")
    parser.add_argument("--general-all", action="store_true",
                        help="also time every example engine on the rows of its .fld file")
    parser.add_argument("--out", default=str(HERE / "results" / "engine.json"))
    args = parser.parse_args()
    reps = 3 if args.quick else 7
    n = 200_000 if args.quick else 1_000_000
    report = {
        "machine": _machine(),
        "paper": batch_section(reps, n, n_slow=n // 10, n_point=100 if args.quick else 300),
        "general": general_section(reps, 2_000 if args.quick else 10_000, args.conformance),
        "general_all": general_all_section(5 if args.quick else 15) if args.general_all else {},
        "memory": memory_section(1_000_000 if args.quick else 10_000_000),
        "first_call": first_call_section(),
        "startup_s": startup_section(3 if args.quick else 9),
    }
    print_report(report)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
