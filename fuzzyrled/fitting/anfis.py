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
solve). A step that does not lower the training error is refused and the damping raised.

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

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from fuzzyrled.model import Ruleset
from fuzzyrled.rules import And, Proposition
from fuzzyrled.terms import Constant, Linear
from fuzzyrled.types import FloatArray, IntArray

__all__ = ["AnfisModel", "HybridTrace", "anfis_issue", "hybrid_fit"]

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
            # bell: mu = 1/(1+t), t = |u|^(2b); d mu = -mu^2 dt
            t_over_u = np.where(au > 0, t / np.where(au > 0, u, 1.0), 0.0)
            log_au = np.where(au > 0, np.log(np.where(au > 0, au, 1.0)), 0.0)
        m2 = mu * mu
        d_centre = np.where(bell, m2 * 2.0 * slope * t_over_u / width, mu * u / width)
        d_logw = np.where(bell, m2 * 2.0 * slope * t, mu * u * u)
        d_logb = -m2 * 2.0 * t * log_au * slope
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

    def ruleset_with(self, theta: FloatArray, c: FloatArray) -> Ruleset:
        """The ruleset with these parameters written in (validated)."""
        data = self.ruleset.to_data()
        pos = 0
        for var_name, var in self.ruleset.inputs.items():
            for term_name, term in var.terms.items():
                target = data["inputs"][var_name]["terms"][term_name]
                for f in _PREMISE_FIELDS[term.type]:
                    v = float(theta[pos])
                    target[f] = float(np.exp(v)) if f in _LOG_FIELDS else v
                    pos += 1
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


def hybrid_fit(
    model: AnfisModel,
    x: FloatArray,
    y: FloatArray,
    *,
    epochs: int = 200,
    tolerance: float = 1e-12,
    on_epoch: Callable[[int, FloatArray, FloatArray], None] | None = None,
) -> HybridTrace:
    """Fit premise and consequent parameters by the hybrid rule (least squares + LM steps).

    Parameters
    ----------
    model : AnfisModel
    x : ndarray, shape (N, n_inputs)
        Training inputs, columns in ``model.inputs`` order (already clamped to the ranges).
    y : ndarray, shape (N,)
        Training targets.
    epochs : int
        Most epochs (one least-squares solve and one accepted or refused LM step each).
    tolerance : float
        Stop when a step lowers the training mean squared error by less than this, relatively.
    on_epoch : callable, optional
        Called as ``on_epoch(epoch, theta, c)`` after each epoch (for a checking error).

    Returns
    -------
    HybridTrace
    """
    theta = model.premise_vector()
    c, err = model.solve(x, y, theta)
    history = [err]
    damping = 1e-3
    if on_epoch is not None:
        on_epoch(0, theta, c)
    epoch = 0
    for epoch in range(1, epochs + 1):  # noqa: B007 - the count is returned
        design = model.design(x, model.wbar(x, theta))
        jac = np.hstack([model.premise_jacobian(x, theta, c), design])
        residual = model.predict(x, theta, c) - y
        jtj, jtr = jac.T @ jac, jac.T @ residual
        n = len(theta)
        accepted = False
        while damping < 1e10:
            full = cho_solve(
                cho_factor(jtj + damping * np.diag(np.diag(jtj) + 1e-12)), -jtr
            )
            step = full[:n]
            c_new, err_new = model.solve(x, y, theta + step)
            if np.isfinite(err_new) and err_new < err:
                accepted, damping = True, max(damping / 10.0, 1e-12)
                break
            damping *= 10.0
        if not accepted:
            history.append(err)
            break
        gain = (err * err - err_new * err_new) / max(err * err, np.finfo(float).tiny)
        theta, c, err = theta + step, c_new, err_new
        history.append(err)
        if on_epoch is not None:
            on_epoch(epoch, theta, c)
        if gain < tolerance:
            break
    return HybridTrace(theta, c, history, epoch)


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

