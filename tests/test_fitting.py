"""Fitting rulesets to data: recovery of known rulesets, analytic derivatives, valid candidates."""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import fuzzyrled
from cli.main import app
from fuzzyrled.fitting.anfis import AnfisModel, anfis_issue, hybrid_fit, step_length_factor
from fuzzyrled.fitting.api import fit, predict
from fuzzyrled.fitting.data import DataError, Dataset, holdout, k_folds, read_csv
from fuzzyrled.fitting.genfis import grid_partition
from fuzzyrled.fitting.params import parameterise
from fuzzyrled.fitting.search import minimise
from fuzzyrled.fitting.series import mackey_glass, mackey_glass_dataset
from fuzzyrled.terms import SUPPORT_TOLERANCE

RUNNER = CliRunner()


def _sugeno(centres: tuple[float, float], c: list[float], kind: str = "bell") -> fuzzyrled.Ruleset:
    """Two inputs, two terms each, four first-order rules (the 'true' ruleset of the tests)."""

    def term(m: float) -> dict[str, Any]:
        if kind == "bell":
            return {"type": "bell", "center": m, "width": 0.6, "slope": 1.5}
        return {"type": "gaussian", "mean": m, "sigma": 0.5}

    outs = {
        f"r{k}": {"type": "linear", "coefficients": {"u": c[3 * k], "v": c[3 * k + 1]},
                  "constant": c[3 * k + 2]}
        for k in range(4)
    }
    rules = [
        f"if u is {a} and v is {b} then y is r{2 * i + j}"
        for i, a in enumerate(("lo", "hi")) for j, b in enumerate(("lo", "hi"))
    ]
    return fuzzyrled.Ruleset.model_validate({
        "name": "truth",
        "inputs": {
            "u": {"range": [-1, 1], "terms": {"lo": term(centres[0]), "hi": term(centres[1])}},
            "v": {"range": [-1, 1], "terms": {"lo": term(-0.4), "hi": term(0.5)}},
        },
        "outputs": {"y": {"range": [-5, 5], "terms": outs}},
        "operators": {"and": "product"},
        "defuzzifier": "weighted_average",
        "rules": {"list": rules},
    })


TRUE_C = [1.0, -0.5, 0.2, 0.3, 0.8, -1.0, -1.2, 0.1, 0.5, 0.0, 2.0, -0.3]


def _data_of(rs: fuzzyrled.Ruleset, n: int = 400, seed: int = 0) -> Dataset:
    rng = np.random.default_rng(seed)
    cols = {"u": rng.uniform(-1, 1, n), "v": rng.uniform(-1, 1, n)}
    ds = Dataset(cols)
    cols["y"] = predict(rs, ds)
    return Dataset(cols)


def test_consequents_of_a_known_ruleset_are_recovered_exactly_from_its_premise() -> None:
    truth = _sugeno((-0.5, 0.4), TRUE_C)
    start = _sugeno((-0.5, 0.4), [0.0] * 12)  # true premise, zero consequents
    data = _data_of(truth)
    result = fit(start, data, epochs=1)
    got = AnfisModel.of(result.ruleset).consequent_vector()
    assert np.allclose(got, TRUE_C, atol=1e-8)
    assert result.train_rmse < 1e-10


@pytest.mark.parametrize("kind", ["bell", "gaussian"])
def test_a_known_ruleset_is_recovered_from_shifted_premises(kind: str) -> None:
    truth = _sugeno((-0.5, 0.4), TRUE_C, kind)
    start = _sugeno((-0.3, 0.2), [0.0] * 12, kind)
    data = _data_of(truth)
    result = fit(start, data, holdout_fraction=0.25, epochs=300)
    assert result.method == "hybrid"
    assert result.train_rmse < 1e-10 and result.check_rmse < 1e-10
    lo, hi = result.ruleset.inputs["u"].terms.values()
    if kind == "bell":
        assert (lo.center, hi.center, lo.width) == pytest.approx((-0.5, 0.4, 0.6))  # type: ignore[union-attr]
    else:
        # two gaussians of one sigma: the normalised strengths depend on x only through
        # exp(x (m1 - m2) / s^2 - (m1^2 - m2^2) / (2 s^2)), so only these two are identifiable
        m1, m2, s2 = lo.mean, hi.mean, lo.sigma**2  # type: ignore[union-attr]
        assert (m1 - m2) / s2 == pytest.approx(-0.9 / 0.25)
        assert (m1**2 - m2**2) / (2 * s2) == pytest.approx((0.25 - 0.16) / 0.5)


def test_premise_jacobian_matches_central_differences() -> None:
    model = AnfisModel.of(_sugeno((-0.5, 0.4), TRUE_C))
    x = np.random.default_rng(1).uniform(-1, 1, (50, 2))
    theta, c = model.premise_vector(), model.consequent_vector()
    jac = model.premise_jacobian(x, theta, c)
    h = 1e-6
    for p in range(len(theta)):
        d = np.zeros_like(theta)
        d[p] = h
        numeric = (model.predict(x, theta + d, c) - model.predict(x, theta - d, c)) / (2 * h)
        assert np.allclose(jac[:, p], numeric, rtol=1e-5, atol=1e-7), p


def test_a_gradient_descent_step_has_the_step_length_and_the_fit_returns_its_best() -> None:
    truth = _sugeno((-0.5, 0.4), TRUE_C)
    model = AnfisModel.of(_sugeno((-0.3, 0.2), [0.0] * 12))
    data = _data_of(truth)
    x, y = data.matrix(model.inputs), data.columns["y"]
    thetas: list[np.ndarray] = []
    trace = hybrid_fit(model, x, y, epochs=60, premise_step="gd", step_size=0.01,
                       on_epoch=lambda e, theta, c: thetas.append(theta))
    assert np.linalg.norm(thetas[1] - thetas[0]) == pytest.approx(0.01)  # Jang: |step| = k
    assert min(trace.train_rmse) < 0.5 * trace.train_rmse[0]
    _, err = model.solve(x, y, trace.theta)
    assert err == pytest.approx(min(trace.train_rmse))


def test_step_length_follows_jangs_heuristic() -> None:
    assert step_length_factor([5.0, 4.0, 3.0, 2.0, 1.0]) == 1.1  # 4 decreases in a row
    assert step_length_factor([2.0, 1.0, 2.0, 1.0, 2.0]) == 0.9  # down-up twice
    assert step_length_factor([1.0, 2.0, 3.0, 2.0, 1.0]) == 1.0
    assert step_length_factor([3.0, 2.0, 1.0]) == 1.0  # too short a history


def test_a_premise_is_valid_only_while_every_term_reaches_its_range() -> None:
    model = AnfisModel.of(_sugeno((-0.5, 0.4), TRUE_C))
    theta = model.premise_vector()
    assert model.premise_valid(theta)
    # u's first bell (width 0.6, slope 1.5) is at least the tolerance within
    # 0.6 (1/tol - 1)^(1/3) of its centre: valid while that reaches x = 1
    reach = 0.6 * (1.0 / SUPPORT_TOLERANCE - 1.0) ** (1.0 / 3.0)
    for centre, valid in ((1.0 + 0.99 * reach, True), (1.0 + 1.01 * reach, False)):
        moved = theta.copy()
        moved[0] = centre
        assert model.premise_valid(moved) is valid
    moved[1] = -800.0  # a width that underflows to 0
    assert not model.premise_valid(moved)


@pytest.mark.filterwarnings("ignore::fuzzyrled.errors.RangeWarning")  # fits overshoot the y range
@pytest.mark.parametrize(("target", "terms", "order"), [
    ("abs", 3, 1), ("sin", 3, 0), ("tanh", 4, 0),
])
def test_hybrid_fit_writes_a_valid_ruleset_where_lm_would_push_a_term_off_its_range(
    target: str, terms: int, order: int,
) -> None:
    # regression: these fits raised RulesetError / ValidationError (a bell off [0, 1], a slope
    # of 0) or crashed on a non-finite Jacobian; a step there is now refused
    x = np.linspace(0, 1, 41)
    y = {"abs": np.abs(x - 0.9), "sin": np.sin(6 * x), "tanh": np.tanh(20 * (x - 0.8))}[target]
    data = Dataset({"x": x, "y": y})
    start = grid_partition(data, terms=terms, order=order)  # type: ignore[arg-type]
    start_rmse = fit(start, data, epochs=1).train_rmse  # least squares on the start premise
    result = fit(start, data, epochs=100)
    assert result.train_rmse < start_rmse
    for term in result.ruleset.inputs["x"].terms.values():
        s_lo, s_hi = term.support()
        assert s_hi >= 0.0 and s_lo <= 1.0


def test_fit_command_takes_jangs_gradient_descent(tmp_path: Path) -> None:
    data = _data_of(_sugeno((-0.5, 0.4), TRUE_C), n=60)
    csv = tmp_path / "d.csv"
    rows = zip(*data.columns.values(), strict=True)
    csv.write_text("\n".join(["u,v,y"] + [",".join(repr(float(v)) for v in r) for r in rows]))
    start = tmp_path / "start.yaml"
    assert RUNNER.invoke(app, ["new", str(start), "--from-data", str(csv)]).exit_code == 0
    res = RUNNER.invoke(app, ["fit", str(start), str(csv), "--out", str(tmp_path / "o"),
                              "--epochs", "5", "--premise-step", "gd", "--step-size", "0.02"])
    assert res.exit_code == 0, res.output
    res = RUNNER.invoke(app, ["fit", str(start), str(csv), "--out", str(tmp_path / "o"),
                              "--premise-step", "newton"])
    assert res.exit_code == 2 and "--premise-step: expected lm or gd, got 'newton'" in res.output
    res = RUNNER.invoke(app, ["fit", str(start), str(csv), "--out", str(tmp_path / "o"),
                              "--step-size", "0"])
    assert res.exit_code == 2 and "--step-size: expected a number > 0, got 0" in res.output


def test_fit_refuses_an_unknown_premise_step_and_a_non_positive_step_size() -> None:
    data = _data_of(_sugeno((-0.5, 0.4), TRUE_C), n=20)
    start = _sugeno((-0.3, 0.2), [0.0] * 12)
    with pytest.raises(ValueError, match="premise step: expected 'lm' or 'gd', got 'cg'"):
        fit(start, data, premise_step="cg")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="step size: expected a number > 0, got -0.1"):
        fit(start, data, premise_step="gd", step_size=-0.1)


def test_reported_rmse_is_the_engine_rmse_of_the_written_ruleset(tmp_path: Path) -> None:
    data = _data_of(_sugeno((-0.5, 0.4), TRUE_C))
    csv = tmp_path / "d.csv"
    rows = zip(*data.columns.values(), strict=True)
    lines = ["u,v,y"] + [",".join(repr(float(v)) for v in row) for row in rows]
    csv.write_text("\n".join(lines) + "\n")
    start = tmp_path / "start.yaml"
    res = RUNNER.invoke(app, ["new", str(start), "--from-data", str(csv), "--grid", "2"])
    assert res.exit_code == 0, res.output
    out = tmp_path / "out"
    res = RUNNER.invoke(app, ["fit", str(start), str(csv), "--out", str(out), "--holdout", "0.5",
                              "--epochs", "20"])
    assert res.exit_code == 0, res.output
    report = json.loads((out / "report.json").read_text())
    fitted = fuzzyrled.load(out / "ruleset.yaml")
    err = predict(fitted, data) - data.columns["y"]
    assert report["train_rmse"] == pytest.approx(float(np.sqrt(np.mean(err[:200] ** 2))))
    assert report["check_rmse"] == pytest.approx(float(np.sqrt(np.mean(err[200:] ** 2))))
    assert (out / "predicted.png").stat().st_size > 0 and (out / "error.png").exists()
    assert f"checking RMSE {report['check_rmse']:.4g}" in res.output


def test_fit_command_names_a_missing_column_and_refuses_two_splits(tmp_path: Path) -> None:
    csv = tmp_path / "d.csv"
    csv.write_text("a,b\n1,2\n3,4\n")
    res = RUNNER.invoke(app, ["fit", "tipper", str(csv), "--out", str(tmp_path / "o")])
    assert res.exit_code == 1 and "no column 'service', 'food', 'tip'" in res.output
    res = RUNNER.invoke(app, ["fit", "tipper", str(csv), "--out", str(tmp_path / "o"),
                              "--holdout", "0.5", "--k-fold", "2"])
    assert res.exit_code == 2 and "got both" in res.output


def test_a_bad_cell_is_reported_with_file_line_and_column(tmp_path: Path) -> None:
    csv = tmp_path / "d.csv"
    csv.write_text("x,y\n1,2\n3,oops\n")
    with pytest.raises(DataError, match=r"d.csv:3: column y: expected a number, got 'oops'"):
        read_csv(csv)


def test_splits_keep_file_order() -> None:
    train, check = holdout(10, 0.3)
    assert train.tolist() == list(range(7)) and check.tolist() == [7, 8, 9]
    folds = k_folds(7, 3)
    assert [c.tolist() for _, c in folds] == [[0, 1, 2], [3, 4], [5, 6]]
    assert all(sorted(t.tolist() + c.tolist()) == list(range(7)) for t, c in folds)


def test_grid_partition_matches_genfis_layout() -> None:
    ds = Dataset({"a": np.array([0.0, 4.0]), "b": np.array([-1.0, 1.0]), "y": np.zeros(2)})
    rs = grid_partition(ds, terms=3)
    bells = list(rs.inputs["a"].terms.values())
    assert [t.center for t in bells] == [0.0, 2.0, 4.0]  # type: ignore[union-attr]
    assert {t.width for t in bells} == {1.0}  # type: ignore[union-attr]
    assert len(rs.parsed_rules) == 9 and anfis_issue(rs) is None
    assert rs.outputs["y"].range == (0.0, 0.0)  # a constant output: nothing to widen


def test_grid_output_range_is_the_data_widened_by_a_tenth_each_side() -> None:
    ds = Dataset({"x": np.linspace(0, 1, 5), "y": np.array([2.0, 3.0, 4.0, 5.0, 7.0])})
    assert grid_partition(ds).outputs["y"].range == pytest.approx((1.5, 7.5))


def test_a_fit_from_a_grid_start_gives_no_range_warning_and_records_its_premise_step() -> None:
    # regression: the output range was the data's exact extremes, and every fit that overshot
    # them by a hair warned on each evaluation
    x = np.linspace(-10, 10, 201)
    data = Dataset({"x": x, "y": np.sinc(x / np.pi)})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = fit(grid_partition(data, terms=9), data, epochs=30, premise_step="gd")
    assert result.train_rmse < 0.05
    assert result.premise_step == "gd" and result.to_dict()["premise_step"] == "gd"
    mamdani = fit(_mamdani(), Dataset({"x": np.linspace(0, 10, 11), "y": np.full(11, 0.5)}),
                  generations=2)
    assert mamdani.method == "cmaes" and mamdani.premise_step is None


def test_mackey_glass_series_obeys_its_delay_equation() -> None:
    # an independent check: the series at integer times satisfies the integral form of the
    # equation to the accuracy of trapezoidal quadrature on the fine step
    x = mackey_glass(300.0, step=0.01)
    t = np.arange(150, 290)
    xd = x[t - 17]
    rhs = 0.2 * xd / (1 + xd**10) - 0.1 * x[t]
    slope = (x[t + 1] - x[t - 1]) / 2  # central difference over 1 time unit
    assert np.max(np.abs(slope - rhs)) < 0.02
    assert x[0] == 1.2 and 0.2 < x.min() and x.max() < 1.5


def test_mackey_glass_history_is_zero_before_time_zero() -> None:
    # x(t - 17) = 0 for t < 17 (and at 17 from the left), so x decays as 1.2 exp(-0.1 t) on
    # [0, 17]; a regression test: the half steps of the step landing on t = 17 once mixed
    # the history's jump at 0 in (x(17) was 0.2277)
    x = mackey_glass(40.0)
    t = np.arange(18)
    assert np.max(np.abs(x[:18] - 1.2 * np.exp(-0.1 * t))) < 1e-9


def test_mackey_glass_first_step_after_the_delay_matches_the_integral_form() -> None:
    # on [17, 18]: x(18) = x(17) e^-0.1 + int_17^18 e^(-0.1 (18 - s)) g(1.2 e^(-0.1 (s - 17))) ds
    from scipy.integrate import quad

    def g(u: float) -> float:
        return 0.2 * u / (1 + u**10)

    integral, _ = quad(lambda s: np.exp(-0.1 * (18 - s)) * g(1.2 * np.exp(-0.1 * (s - 17))), 17, 18)
    expected = 1.2 * np.exp(-1.7) * np.exp(-0.1) + integral  # 0.2448840...
    assert abs(mackey_glass(20.0)[18] - expected) < 1e-8


def test_mackey_glass_step_0_1_converges_to_the_fine_step_solution() -> None:
    coarse, fine = mackey_glass(200.0), mackey_glass(200.0, step=0.01)
    assert np.max(np.abs(coarse - fine)) < 1e-7


@pytest.mark.filterwarnings("ignore::fuzzyrled.errors.RangeWarning")  # a few rows overshoot
def test_anfis_on_mackey_glass_reaches_jangs_published_errors() -> None:
    # Jang (1993): 16 rules, 104 parameters, training 1.6e-3 and checking 1.5e-3 RMSE (500
    # epochs); on the series of the wrong history the checking RMSE stayed at 2.5e-3
    data = mackey_glass_dataset()
    start = grid_partition(data.take(np.arange(500)), terms=2)
    result = fit(start, data, holdout_fraction=0.5, epochs=40)
    assert result.train_rmse < 1.6e-3 and result.check_rmse < 1.5e-3


def _mamdani() -> fuzzyrled.Ruleset:
    return fuzzyrled.Ruleset.model_validate({
        "name": "m",
        "inputs": {"x": {"range": [0, 10], "terms": {
            "lo": {"type": "trapezoid", "a": "-inf", "b": "-inf", "c": 2, "d": 5},
            "mid": {"type": "triangle", "a": 2, "b": 5, "c": 8},
            "hi": {"type": "trapezoid", "a": 5, "b": 8, "c": "inf", "d": "inf"}}}},
        "outputs": {"y": {"range": [0, 1], "terms": {
            "small": {"type": "triangle", "a": 0, "b": 0, "c": 0.5},
            "big": {"type": "triangle", "a": 0.5, "b": 1, "c": 1}}}},
        "defuzzifier": "centroid",
        "rules": {"list": ["if x is lo then y is small", "if x is mid then y is big",
                           "if x is hi then y is small"]},
    })


def test_derivative_free_fit_is_deterministic_and_lowers_the_error() -> None:
    truth = _mamdani()
    xs = np.linspace(0, 10, 80)
    shifted = parameterise(truth, ["inputs.x.terms"]).ruleset([0.6, -0.4, 0.0, 0.3])
    data = Dataset({"x": xs, "y": predict(shifted, Dataset({"x": xs}))})
    start_rmse = float(np.sqrt(np.mean((predict(truth, data) - data.columns["y"]) ** 2)))
    runs = [fit(truth, data, method="cmaes", generations=25, seed=3) for _ in range(2)]
    assert runs[0].method == "cmaes"
    assert runs[0].train_rmse < 0.2 * start_rmse
    assert runs[0].ruleset == runs[1].ruleset and runs[0].curve_train == runs[1].curve_train


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-8, 8), min_size=11, max_size=11), st.booleans())
def test_every_candidate_is_a_valid_ordered_covering_ruleset(z: list[float], sym: bool) -> None:
    base = fuzzyrled.load_builtin("rled_avoidance")
    specs = ["inputs.d.terms", "inputs.e.terms", "outputs.F.terms"]
    p = parameterise(base, specs, symmetric=True)
    if not sym:
        p = parameterise(base, specs, freeze=["inputs.d.terms.CL"])
        z = (z * 2)[: p.size]
    rs = p.ruleset(z)  # validates
    for name in ("d", "e"):
        var = rs.inputs[name]
        # the breakpoints themselves are on the grid: a term narrower than its spacing peaks there
        corners = [getattr(t, k, np.nan) for t in var.terms.values() for k in "abcd"]
        grid = np.union1d(np.linspace(*var.range, 2001), np.clip(corners, *var.range))
        grid = grid[np.isfinite(grid)]
        total = sum(t.membership(grid) for t in var.terms.values())
        assert np.all(total > 0.0), name  # still covering
        peaks = [float(grid[np.argmax(t.membership(grid))]) for t in var.terms.values()]
        assert peaks == sorted(peaks)  # still ordered
    levels = [t.value for t in rs.outputs["F"].terms.values()]  # type: ignore[union-attr]
    assert levels == sorted(levels, reverse=True)
    if sym:
        assert np.allclose(levels, -np.array(levels[::-1]))
    else:
        cl = rs.inputs["d"].terms["CL"]
        assert (cl.a, cl.b, cl.c, cl.d) == (-1.0, -0.4, 0.0, 0.0)  # type: ignore[union-attr]


def test_parameterisation_start_is_the_base_ruleset() -> None:
    base = fuzzyrled.load_builtin("rled_avoidance")
    p = parameterise(base, ["inputs.d.terms", "outputs.F.terms"], symmetric=True)
    assert p.ruleset(p.start) == base
    with pytest.raises(ValueError, match="did you mean 'e'"):
        parameterise(base, ["inputs.ee.terms"])


@pytest.mark.parametrize("method", ["cmaes", "de"])
def test_search_finds_a_known_optimum_and_repeats_itself(method: str) -> None:
    def f(zs: np.ndarray) -> np.ndarray:
        return np.sum((zs - np.array([0.3, -0.7, 0.5])) ** 2, axis=1)

    runs = [
        minimise(f, np.zeros(3), method=method, seed=5, generations=80)  # type: ignore[arg-type]
        for _ in range(2)
    ]
    assert np.allclose(runs[0].best_z, [0.3, -0.7, 0.5], atol=1e-2)
    assert runs[0].values == runs[1].values


@settings(max_examples=30, deadline=None)
@given(st.floats(-30, 30))
def test_rule_weights_stay_in_0_1_and_are_patched_inside_their_sentence(zw: float) -> None:
    from fuzzyrled.io.patch import patch_numbers
    from fuzzyrled.io.yaml import builtin_path

    text = builtin_path("sugeno_linear").read_text()
    p = parameterise(fuzzyrled.loads(text), ["rules.weights"])
    assert p.size == 1  # only "... then y is brake with 0.5" carries a weight
    values = p.values([zw])
    (path,) = values
    assert 0.0 <= values[path] <= 1.0
    back = fuzzyrled.loads(patch_numbers(text, values))
    weights = [r.rule.weight for r in back.parsed_rules]
    assert weights[2] == pytest.approx(values[path], rel=1e-5, abs=1e-12)
    assert weights[:2] + weights[3:] == [1.0, 1.0, 1.0]
    with pytest.raises(ValueError, match="no rule sentence ends in 'with WEIGHT'"):
        parameterise(fuzzyrled.load_builtin("rled_avoidance"), ["rules.weights"])
