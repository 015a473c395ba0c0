r"""ANFIS: the hybrid learning rule of a first-order (or zero-order) Takagi–Sugeno ruleset.

Jang's adaptive network (Jang 1993, "ANFIS: adaptive-network-based fuzzy inference system") is a
Takagi–Sugeno ruleset with the product t-norm and the weighted average. Its output

.. math:: \hat y(x) = \sum_r \bar w_r(x; \theta)\, f_{k(r)}(x; c), \qquad
          \bar w_r = w_r / \textstyle\sum_s w_s, \qquad
          w_r = \omega_r \prod_i \mu_{i, t(r, i)}(x_i; \theta)

is linear in the consequent parameters ``c`` (the coefficients and constants of the output
terms) and smooth in the premise parameters ``θ`` (the centres, widths and slopes of the input
terms). The hybrid rule alternates, per epoch: ``c`` by linear least squares for the current
``θ``, then one Levenberg–Marquardt step on ``θ`` computed from the joint system of ``θ`` and
``c`` (the analytic Jacobian; the consequents' step is then replaced by the next least-squares
solve). A step that does not lower the training error, or that would move a term's support off
its input's range (the ruleset would not validate), is refused and the damping raised.

Premise parameters are optimised in a space where every value is valid: widths, sigmas and
slopes by their logarithm, so no candidate ever has a non-positive width. Supported terms: input
``bell`` and ``gaussian``; output ``constant`` and ``linear``; antecedents that are one
proposition or an ``and`` of propositions without hedges or ``not``; ``and: product``;
defuzzifier ``weighted_average``. :func:`anfis_issue` says why a ruleset does not qualify (the
fitting then falls back to the derivative-free optimisers).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from fuzzyrled.model import Ruleset
from fuzzyrled.rules import And, Proposition
from fuzzyrled.terms import Constant, Linear
from fuzzyrled.types import FloatArray, IntArray

__all__ = [
    "AnfisModel", "HybridTrace", "PremiseStep", "anfis_issue", "hybrid_fit", "step_length_factor",
]

_PREMISE_FIELDS = {"bell": ("center", "width", "slope"), "gaussian": ("mean", "sigma")}
_LOG_FIELDS = {"width", "slope", "sigma"}


def anfis_issue(ruleset: Ruleset) -> str | None:
    """Why ``ruleset`` cannot take the hybrid rule (None when it can).

    Examples
    --------
    >>> import fuzzyrled
    >>> anfis_issue(fuzzyrled.load_builtin("rled_avoidance"))
    "input d: term FL is a trapezoid (the hybrid rule needs 'bell' or 'gaussian' terms)"
    """
    if len(ruleset.outputs) != 1:
        return f"expected one output, got {len(ruleset.outputs)}"
    (name,) = ruleset.outputs
    if ruleset.output_defuzzifier(name).type != "weighted_average":
        return f"output {name}: expected the weighted_average defuzzifier"
    if ruleset.operators.and_ != "product":
        return f"expected 'and: product', got {ruleset.operators.and_!r}"
    if ruleset.output_aggregation(name) is not None:
        return "expected no aggregation s-norm (the textbook Takagi-Sugeno average)"
    if ruleset.operators.activation.type != "general":
        return "expected the general activation"
    for term_name, term in ruleset.outputs[name].terms.items():
        if not isinstance(term, (Constant, Linear)):
            return f"output {name}: term {term_name} is a {term.type} (expected constant or linear)"
    for var_name, var in ruleset.inputs.items():
        for term_name, term in var.terms.items():
            if term.type not in _PREMISE_FIELDS or getattr(term, "height", 1.0) != 1.0:
                return (
                    f"input {var_name}: term {term_name} is a {term.type} (the hybrid rule "
                    "needs 'bell' or 'gaussian' terms)"
                )
    for rule, _ in ruleset.parsed_rules:
        props = rule.antecedent.operands if isinstance(rule.antecedent, And) else (rule.antecedent,)
        if not all(isinstance(p, Proposition) and not p.hedges for p in props):
            return f"rule {rule.text!r}: expected propositions joined by 'and', no hedges or 'not'"
        if len({p.variable for p in props if isinstance(p, Proposition)}) != len(props):
            return f"rule {rule.text!r}: an input appears twice"
        if len(rule.consequents) != 1 or rule.consequents[0].hedges:
            return f"rule {rule.text!r}: expected one consequent without hedges"
        if rule.consequents[0].weight != 1.0:
            return f"rule {rule.text!r}: expected no consequent weight"
    return None


@dataclass(frozen=True)
class AnfisModel:
    """The arrays of a qualifying ruleset, and its forward model and Jacobian.

    Attributes
    ----------
    ruleset : Ruleset
        The ruleset the structure came from (its numbers are the starting point).
    inputs : tuple of str
        Input names, in column order of ``x``.
    term_input, term_family : ndarray of int, shape (T,)
        Input column and family (0 bell, 1 gaussian) of each input term.
    rule_terms : ndarray of int, shape (R, n_inputs)
        Global input-term index per rule and input (-1: the input is not in the rule).
    rule_weight : ndarray, shape (R,)
    rule_output : ndarray of int, shape (R,)
        Output-term index of each rule.
    columns : list of (int, int)
        Consequent parameters as (output term, input column or -1 for the constant).
    """

    ruleset: Ruleset
    inputs: tuple[str, ...]
    term_input: IntArray
    term_family: IntArray
    rule_terms: IntArray
    rule_weight: FloatArray
    rule_output: IntArray
    columns: tuple[tuple[int, int], ...]

    @classmethod
    def of(cls, ruleset: Ruleset) -> AnfisModel:
        """The structure of ``ruleset`` (which must qualify, see :func:`anfis_issue`)."""
        issue = anfis_issue(ruleset)
        if issue is not None:
            raise ValueError(issue)
        inputs = tuple(ruleset.inputs)
        index: dict[tuple[str, str], int] = {}
        term_input: list[int] = []
        family: list[int] = []
        for i, (var_name, var) in enumerate(ruleset.inputs.items()):
            for term_name, term in var.terms.items():
                index[(var_name, term_name)] = len(term_input)
                term_input.append(i)
                family.append(0 if term.type == "bell" else 1)
        (out_name,) = ruleset.outputs
        out_terms = list(ruleset.outputs[out_name].terms)
        rule_terms = np.full((len(ruleset.parsed_rules), len(inputs)), -1, dtype=np.intp)
        weights, outputs = [], []
        for r, (rule, _) in enumerate(ruleset.parsed_rules):
            ante = rule.antecedent
            props = ante.operands if isinstance(ante, And) else (ante,)
            for p in props:
                assert isinstance(p, Proposition)  # checked by anfis_issue
                rule_terms[r, inputs.index(p.variable)] = index[(p.variable, p.term)]
            weights.append(rule.weight)
            outputs.append(out_terms.index(rule.consequents[0].term))
        columns: list[tuple[int, int]] = []
        for k, term in enumerate(ruleset.outputs[out_name].terms.values()):
            if isinstance(term, Linear):
                columns += [(k, inputs.index(v)) for v in term.coefficients]
            columns.append((k, -1))
        return cls(
            ruleset, inputs, np.array(term_input, dtype=np.intp), np.array(family, dtype=np.intp),
            rule_terms, np.array(weights, float), np.array(outputs, dtype=np.intp), tuple(columns),
        )

    # ------------------------------------------------------------------ parameters

    def premise_vector(self) -> FloatArray:
        """The premise parameters of the ruleset, in optimisation space (logs of widths)."""
        values = []
        for var in self.ruleset.inputs.values():
            for term in var.terms.values():
                for f in _PREMISE_FIELDS[term.type]:
                    v = float(getattr(term, f))
                    values.append(np.log(v) if f in _LOG_FIELDS else v)
        return np.array(values)

    def consequent_vector(self) -> FloatArray:
        """The consequent parameters of the ruleset, in :attr:`columns` order."""
        (out,) = self.ruleset.outputs.values()
        terms = list(out.terms.values())
        values = []
        for k, col in self.columns:
            term = terms[k]
            if isinstance(term, Constant):
                values.append(term.value)
            elif isinstance(term, Linear):
                values.append(term.constant if col < 0 else term.coefficients[self.inputs[col]])
        return np.array(values, float)

    def _premise_arrays(self, theta: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Centre, width and slope per term (slope 1 for gaussians: width is sigma)."""
        t = len(self.term_input)
        centre, width, slope = np.empty(t), np.empty(t), np.ones(t)
        pos = 0
        for j in range(t):
            centre[j], width[j] = theta[pos], np.exp(theta[pos + 1])
            if self.term_family[j] == 0:
                slope[j] = np.exp(theta[pos + 2])
                pos += 3
            else:
                pos += 2
        return centre, width, slope

    # ------------------------------------------------------------------ forward model

    def memberships(self, x: FloatArray, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Membership of every term and its derivatives in optimisation space.

        Parameters
        ----------
        x : ndarray, shape (N, n_inputs)
        theta : ndarray, shape (P,)
            Premise parameters (:meth:`premise_vector` layout).

        Returns
        -------
        mu : ndarray, shape (N, T)
        dmu : ndarray, shape (N, P)
            Derivative of each term's membership by each of its own parameters (column p
            belongs to the term that owns parameter p).
        """
        centre, width, slope = self._premise_arrays(theta)
        xs = x[:, self.term_input]
        u = (xs - centre) / width
        bell = self.term_family == 0
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            au = np.abs(u)
            t = np.where(bell, np.power(au, 2.0 * slope), 0.0)
            mu = np.where(bell, 1.0 / (1.0 + t), np.exp(-0.5 * u * u))
            # bell: mu = 1/(1+t), t = |u|^(2b); d mu = -mu^2 dt, and mu^2 t = (t mu) mu stays
            # finite (-> 0) where t overflows (a steep slope far from the centre)
            q = np.where(np.isinf(t), 0.0, (t * mu) * mu)
            inv_u = np.where(au > 0, 1.0 / np.where(au > 0, u, 1.0), 0.0)
            log_au = np.where(au > 0, np.log(np.where(au > 0, au, 1.0)), 0.0)
            d_centre = np.where(bell, q * 2.0 * slope * inv_u / width, mu * u / width)
            d_logw = np.where(bell, q * 2.0 * slope, mu * u * u)
            d_logb = -q * 2.0 * slope * log_au
        parts = []
        for j in range(len(centre)):
            parts += [d_centre[:, j], d_logw[:, j]]
            if bell[j]:
                parts.append(d_logb[:, j])
        return mu, np.stack(parts, axis=1)

    def strengths(self, mu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Rule strengths ``w`` (N, R) and, per input, the product of the other factors.

        Returns
        -------
        w : ndarray, shape (N, R)
        others : ndarray, shape (N, R, n_inputs)
            ``ω_r`` times the product of the rule's memberships except input ``i``'s.
        """
        padded = np.concatenate([mu, np.ones((mu.shape[0], 1))], axis=1)
        factors = padded[:, self.rule_terms]  # (N, R, n_in); index -1 picks the 1s column
        n_in = factors.shape[2]
        ones = np.ones(factors.shape[:2] + (1,))
        before = np.cumprod(np.concatenate([ones, factors[:, :, :-1]], axis=2), axis=2)
        after = np.cumprod(np.concatenate([ones, factors[:, :, :0:-1]], axis=2), axis=2)[
            :, :, ::-1
        ]
        others = before * after * self.rule_weight[None, :, None]
        w = others[:, :, 0] * factors[:, :, 0] if n_in else np.tile(self.rule_weight, (len(mu), 1))
        return w, others

    def design(self, x: FloatArray, wbar: FloatArray) -> FloatArray:
        """Least-squares design matrix (N, C): ``ŷ = design @ c``."""
        per_term = np.zeros((len(x), int(self.rule_output.max()) + 1))
        np.add.at(per_term.T, self.rule_output, wbar.T)
        cols = [per_term[:, k] * (x[:, i] if i >= 0 else 1.0) for k, i in self.columns]
        return np.stack(cols, axis=1)

    def levels(self, x: FloatArray, c: FloatArray) -> FloatArray:
        """Output level ``f_k(x)`` of every rule, shape (N, R)."""
        n_terms = int(self.rule_output.max()) + 1
        f = np.zeros((len(x), n_terms))
        for (k, i), value in zip(self.columns, c, strict=True):
            f[:, k] += value * (x[:, i] if i >= 0 else 1.0)
        return f[:, self.rule_output]

    def wbar(self, x: FloatArray, theta: FloatArray) -> FloatArray:
        """Normalised rule strengths (N, R) for premise ``theta``."""
        mu, _ = self.memberships(x, theta)
        w, _ = self.strengths(mu)
        out: FloatArray = w / np.maximum(w.sum(axis=1, keepdims=True), np.finfo(float).tiny)
        return out

    def solve(self, x: FloatArray, y: FloatArray, theta: FloatArray) -> tuple[FloatArray, float]:
        """Consequents by linear least squares for premise ``theta``, and the training RMSE."""
        a = self.design(x, self.wbar(x, theta))
        c = least_squares(a, y)
        return c, _rmse(a @ c - y)

    def predict(self, x: FloatArray, theta: FloatArray, c: FloatArray) -> FloatArray:
        """``ŷ`` at ``x`` (N, n_inputs) -> (N,)."""
        mu, _ = self.memberships(x, theta)
        w, _ = self.strengths(mu)
        s = np.maximum(w.sum(axis=1), np.finfo(float).tiny)
        return np.einsum("nr,nr->n", w, self.levels(x, c)) / s

    def premise_jacobian(self, x: FloatArray, theta: FloatArray, c: FloatArray) -> FloatArray:
        """``∂ŷ/∂θ`` at fixed consequents, shape (N, P)."""
        mu, dmu = self.memberships(x, theta)
        w, others = self.strengths(mu)
        s = np.maximum(w.sum(axis=1), np.finfo(float).tiny)
        f = self.levels(x, c)
        y = np.einsum("nr,nr->n", w, f) / s
        g = (f - y[:, None]) / s[:, None]  # ∂ŷ/∂w_r
        owner = np.repeat(np.arange(len(self.term_family)), np.where(self.term_family == 0, 3, 2))
        dw_dmu = np.zeros((len(x), len(self.term_family)))
        for i in range(self.rule_terms.shape[1]):
            used = self.rule_terms[:, i] >= 0
            contribution = g[:, used] * others[:, used, i]
            np.add.at(dw_dmu.T, self.rule_terms[used, i], contribution.T)
        jac: FloatArray = dw_dmu[:, owner] * dmu
        return jac

    def premise_fields(self, theta: FloatArray) -> list[tuple[str, str, dict[str, float]]]:
        """``(input, term, {field: value})`` of every input term for premise ``theta``."""
        out = []
        pos = 0
        for var_name, var in self.ruleset.inputs.items():
            for term_name, term in var.terms.items():
                fields = {}
                for f in _PREMISE_FIELDS[term.type]:
                    v = float(theta[pos])
                    fields[f] = float(np.exp(v)) if f in _LOG_FIELDS else v
                    pos += 1
                out.append((var_name, term_name, fields))
        return out

    def premise_valid(self, theta: FloatArray) -> bool:
        """Whether every term of premise ``theta`` is finite and reaches its input's range.

        The ruleset validation refuses a term whose support (where it is at least the library's
        support tolerance) misses its variable's range; a premise step that would move a term
        there is refused like one that raises the error, so every candidate stays writable.
        """
        for var_name, term_name, fields in self.premise_fields(theta):
            if not all(np.isfinite(v) and (v > 0.0 or f not in _LOG_FIELDS)
                       for f, v in fields.items()):
                return False
            lo, hi = self.ruleset.inputs[var_name].range
            term = self.ruleset.inputs[var_name].terms[term_name].model_copy(update=fields)
            s_lo, s_hi = term.support()
            if s_hi < lo or s_lo > hi:
                return False
        return True

    def ruleset_with(self, theta: FloatArray, c: FloatArray) -> Ruleset:
        """The ruleset with these parameters written in (validated)."""
        data = self.ruleset.to_data()
        for var_name, term_name, fields in self.premise_fields(theta):
            data["inputs"][var_name]["terms"][term_name].update(fields)
        ((out_name, out),) = self.ruleset.outputs.items()
        names = list(out.terms)
        for (k, i), value in zip(self.columns, c, strict=True):
            target = data["outputs"][out_name]["terms"][names[k]]
            if i < 0:
                target["value" if target["type"] == "constant" else "constant"] = float(value)
            else:
                target["coefficients"][self.inputs[i]] = float(value)
        return Ruleset.model_validate(data)


@dataclass(frozen=True)
class HybridTrace:
    """What :func:`hybrid_fit` found, and its error per epoch.

    Attributes
    ----------
    theta, c : ndarray
        Best premise (optimisation space) and consequent parameters.
    train_rmse : list of float
        Training RMSE after each epoch (epoch 0: least squares on the starting premise).
    epochs : int
        Epochs run.
    """

    theta: FloatArray
    c: FloatArray
    train_rmse: list[float]
    epochs: int


PremiseStep = Literal["lm", "gd"]
"""How the hybrid rule moves the premise: Levenberg–Marquardt or Jang's gradient descent."""


def hybrid_fit(
    model: AnfisModel,
    x: FloatArray,
    y: FloatArray,
    *,
    epochs: int = 200,
    premise_step: PremiseStep = "lm",
    step_size: float = 0.01,
    tolerance: float = 1e-12,
    on_epoch: Callable[[int, FloatArray, FloatArray], None] | None = None,
) -> HybridTrace:
    """Fit premise and consequent parameters by the hybrid rule (least squares + premise steps).

    Parameters
    ----------
    model : AnfisModel
    x : ndarray, shape (N, n_inputs)
        Training inputs, columns in ``model.inputs`` order (already clamped to the ranges).
    y : ndarray, shape (N,)
        Training targets.
    epochs : int
        Most epochs (one least-squares solve and one premise step each).
    premise_step : {"lm", "gd"}
        ``lm``: a Levenberg–Marquardt step on the joint system, refused (and the damping
        raised) unless it lowers the training error; stops when no damping helps or the gain
        is below ``tolerance``. ``gd``: Jang's (1993) steepest descent, a step of length
        ``step_size`` (in optimisation space) against the gradient, always taken; the length
        grows by 10 % after 4 error decreases in a row and shrinks by 10 % after two
        up-down alternations (MATLAB ``anfis``'s defaults 0.01, 1.1, 0.9); the premise of the
        least training error is returned.
    step_size : float
        Initial step length of ``gd``.
    tolerance : float
        ``lm``: stop when a step lowers the training mean squared error by less than this,
        relatively.
    on_epoch : callable, optional
        Called as ``on_epoch(epoch, theta, c)`` after each epoch (for a checking error).

    Returns
    -------
    HybridTrace
    """
    theta = model.premise_vector()
    c, err = model.solve(x, y, theta)
    history = [err]
    best = (err, theta, c)
    damping, size = 1e-3, step_size
    if on_epoch is not None:
        on_epoch(0, theta, c)
    epoch = 0
    for epoch in range(1, epochs + 1):  # noqa: B007 - the count is returned
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            jac = model.premise_jacobian(x, theta, c)
            residual = model.predict(x, theta, c) - y
            if not (np.all(np.isfinite(jac)) and np.all(np.isfinite(residual))):
                break  # a premise this steep has no usable derivative: keep the best so far
            if premise_step == "gd":
                moved = _descent_step(model, x, y, theta, jac.T @ residual, size)
            else:
                moved, damping = _lm_step(model, x, y, theta, c, err, jac, residual, damping)
        if moved is None:
            history.append(err)
            break
        gain = (err * err - moved[2] ** 2) / max(err * err, np.finfo(float).tiny)
        theta, c, err = moved
        history.append(err)
        best = min(best, (err, theta, c), key=lambda b: b[0])
        if premise_step == "gd":
            size *= step_length_factor(history)
        if on_epoch is not None:
            on_epoch(epoch, theta, c)
        if premise_step == "lm" and gain < tolerance:
            break
    return HybridTrace(best[1], best[2], history, epoch)


Moved = tuple[FloatArray, FloatArray, float]


def _lm_step(
    model: AnfisModel, x: FloatArray, y: FloatArray, theta: FloatArray, c: FloatArray,
    err: float, jac_premise: FloatArray, residual: FloatArray, damping: float,
) -> tuple[Moved | None, float]:
    """One accepted Levenberg–Marquardt premise step (or None) and the next damping."""
    jac = np.hstack([jac_premise, model.design(x, model.wbar(x, theta))])
    jtj, jtr = jac.T @ jac, jac.T @ residual
    n = len(theta)
    while damping < 1e10:
        full = cho_solve(cho_factor(jtj + damping * np.diag(np.diag(jtj) + 1e-12)), -jtr)
        step = full[:n]
        c_new, err_new = model.solve(x, y, theta + step)
        if np.isfinite(err_new) and err_new < err and model.premise_valid(theta + step):
            return (theta + step, c_new, err_new), max(damping / 10.0, 1e-12)
        damping *= 10.0
    return None, damping


def _descent_step(
    model: AnfisModel, x: FloatArray, y: FloatArray, theta: FloatArray, gradient: FloatArray,
    size: float,
) -> Moved | None:
    """Jang's premise step: length ``size`` against the gradient, then least squares.

    A step that would leave a term off its input's range (or the error non-finite) is halved
    until it does not; None when none of 30 halvings does (or the gradient is zero).
    """
    norm = float(np.linalg.norm(gradient))
    if not norm > 0.0:
        return None
    step = -size * gradient / norm
    for _ in range(30):
        c_new, err_new = model.solve(x, y, theta + step)
        if np.isfinite(err_new) and model.premise_valid(theta + step):
            return theta + step, c_new, err_new
        step = step / 2.0
    return None


def step_length_factor(history: list[float]) -> float:
    """Jang's step-length heuristic on the training errors so far: 1.1, 0.9 or 1.

    1.1 after four decreases in a row (the last five errors), 0.9 after two up-down
    alternations (the last four changes alternate in sign), 1 otherwise.

    Examples
    --------
    >>> step_length_factor([5.0, 4.0, 3.0, 2.0, 1.0]), step_length_factor([1.0, 2.0, 1.0, 2.0, 1.0])
    (1.1, 0.9)
    """
    if len(history) < 5:
        return 1.0
    d = np.diff(history[-5:])
    if np.all(d < 0):
        return 1.1
    if np.all(d[:-1] * d[1:] < 0):
        return 0.9
    return 1.0


def least_squares(a: FloatArray, y: FloatArray) -> FloatArray:
    """``argmin ‖a c − y‖`` by the normal equations, one refinement step, a tiny ridge.

    The normal equations (a C × C solve) rather than LAPACK's SVD or QR of the N × C matrix:
    on this shared 2-core machine the multi-threaded SVD of a 500 × 80 matrix took 0.7 s, the
    80 × 80 Cholesky 0.1 ms. The ridge (1e-12 of the largest diagonal entry) keeps a rank-deficient
    design solvable; the refinement step recovers the accuracy the squaring of the condition
    number costs.
    """
    gram = a.T @ a
    ridge = 1e-12 * max(float(np.max(np.diag(gram), initial=0.0)), np.finfo(float).tiny)
    factor = cho_factor(gram + ridge * np.eye(len(gram)))
    c: FloatArray = cho_solve(factor, a.T @ y)
    c = c + cho_solve(factor, a.T @ (y - a @ c))
    return c


def _rmse(residual: FloatArray) -> float:
    return float(np.sqrt(np.mean(residual * residual)))

