"""Free numbers of a ruleset as an unconstrained vector, every point of which is a valid ruleset.

:class:`Parameterisation` picks the numbers an optimiser may change (:func:`parameterise`): the
positions of the terms of the chosen variables (triangle, trapezoid and ``points`` breakpoints,
gaussian means, bell and sigmoid centres, constant output levels) and the widths of curved terms
(gaussian sigma, bell width). It encodes them so that any vector ``z`` of real numbers decodes to
a ruleset that validates and keeps its shape:

- Positions are pooled per variable: the distinct values strictly inside the variable's range,
  sorted. Values that must not move (the range ends, infinite shoulders, values outside the
  range, every number of a frozen term and, with ``symmetric``, the centre of the range) cut the
  range into segments; inside a segment of length ``S`` holding ``k`` free values the ``k + 1``
  gaps are ``g = m + (S - (k + 1) m) softmax(z)`` (``m``, the smallest gap, is 1 % of the
  smallest gap of the start). So values never cross, never leave their segment, and terms that
  shared a breakpoint still share it: the terms stay ordered and still cover the range exactly
  as they did. With ``symmetric`` (and a variable whose values are symmetric about the centre
  of a symmetric range) only the upper half is free and the lower half mirrors it, which keeps
  an antisymmetric rule table antisymmetric.
- Widths are free by their logarithm (always > 0).
- Rule weights (``rules.weights``: every rule sentence ending in ``with WEIGHT``) are free
  through a logistic function (always in (0, 1)); their path ends in :data:`WEIGHT`.

Examples
--------
>>> import fuzzyrled
>>> rs = fuzzyrled.load_builtin("rled_avoidance")
>>> p = parameterise(rs, ["inputs.e.terms"], symmetric=True)
>>> p.size, sorted(p.values(p.start).items())[:2]
(3, [(('inputs', 'e', 'terms', 'BN', 'c'), -1.0), (('inputs', 'e', 'terms', 'BN', 'd'), -0.02)])
>>> p.ruleset(p.start + 5.0) == rs  # a uniform shift of z changes nothing
True
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fuzzyrled.errors import Path
from fuzzyrled.io.patch import WEIGHT, sentence_weight
from fuzzyrled.model import Ruleset
from fuzzyrled.tuning_specs import WEIGHTS, freeze_target, tune_target
from fuzzyrled.types import FloatArray

__all__ = ["Parameterisation", "parameterise"]

_POSITIONS = {
    "triangle": ("a", "b", "c"),
    "trapezoid": ("a", "b", "c", "d"),
    "gaussian": ("mean",),
    "bell": ("center",),
    "sigmoid": ("center",),
    "constant": ("value",),
}
_WIDTHS = {"gaussian": ("sigma",), "bell": ("width",)}


@dataclass(frozen=True)
class _Segment:
    """``k`` free values between two fixed ones; ``slots[j]`` lists where value ``j`` goes."""

    low: float
    high: float
    slots: tuple[tuple[Path, ...], ...]
    mirror: tuple[tuple[Path, ...], ...]  # with symmetry: the mirrored slots of each value
    centre: float
    min_gap: float
    base: tuple[float, ...]  # the start's values (a decoded value this close snaps to them)

    def decode(self, z: FloatArray) -> FloatArray:
        span = self.high - self.low
        e = np.exp(z - z.max())
        gaps = self.min_gap + (span - len(z) * self.min_gap) * e / e.sum()
        values = self.low + np.cumsum(gaps)[:-1]
        base = np.array(self.base)
        close = np.abs(values - base) <= 1e-12 * (self.high - self.low)
        return np.where(close, base, values)

    def encode(self, values: FloatArray) -> FloatArray:
        gaps = np.diff(np.concatenate([[self.low], values, [self.high]]))
        share = (gaps - self.min_gap) / (self.high - self.low - len(gaps) * self.min_gap)
        z = np.log(np.maximum(share, 1e-300))
        return z - z.mean()


@dataclass(frozen=True)
class Parameterisation:
    """The free numbers of a ruleset and their encoding (build with :func:`parameterise`).

    Attributes
    ----------
    base : Ruleset
    start : ndarray, shape (size,)
        The encoding of ``base``'s own numbers.
    """

    base: Ruleset
    segments: tuple[_Segment, ...]
    widths: tuple[Path, ...]
    start: FloatArray
    weights: tuple[tuple[Path, float], ...] = ()  # (path, start weight)

    @property
    def size(self) -> int:
        """Length of ``z``."""
        return len(self.start)

    def values(self, z: Sequence[float] | FloatArray) -> dict[Path, float]:
        """Every free number at ``z``, by its field path in the ruleset's data."""
        z = np.asarray(z, float)
        out: dict[Path, float] = {}
        pos = 0
        for seg in self.segments:
            k = len(seg.slots) + 1
            values = seg.decode(z[pos : pos + k])
            pos += k
            for value, slots, mirrored in zip(values, seg.slots, seg.mirror, strict=True):
                out.update(dict.fromkeys(slots, float(value)))
                out.update(dict.fromkeys(mirrored, float(2 * seg.centre - value)))
        for path, value in zip(self.widths, z[pos : pos + len(self.widths)], strict=True):
            out[path] = float(np.exp(value))
        pos += len(self.widths)
        for (path, base), value in zip(self.weights, z[pos:], strict=True):
            w = float(1.0 / (1.0 + np.exp(-value)))
            out[path] = base if abs(w - _clip_weight(base)) <= 1e-12 else w
        return out

    def ruleset(self, z: Sequence[float] | FloatArray) -> Ruleset:
        """The ruleset at ``z`` (always valid)."""
        data = self.base.to_data()
        for path, value in self.values(z).items():
            _set(data, path, value)
        return Ruleset.model_validate(data)


def parameterise(
    ruleset: Ruleset,
    tune: Iterable[str],
    *,
    freeze: Iterable[str] = (),
    symmetric: bool = False,
) -> Parameterisation:
    """Choose the free numbers of ``ruleset``.

    Parameters
    ----------
    ruleset : Ruleset
    tune : iterable of str
        ``inputs.NAME.terms`` or ``outputs.NAME.terms``: the positions (and widths) of that
        variable's terms.
    freeze : iterable of str
        ``inputs.NAME.terms.TERM`` (or ``outputs...``): terms whose numbers stay.
    symmetric : bool
        Mirror the lower half of every symmetric variable on its upper half.

    Raises
    ------
    ValueError
        An unknown variable or term in ``tune`` or ``freeze`` (with the valid names), or nothing
        left to tune.
    """
    frozen = {_term_of(ruleset, spec) for spec in freeze}
    segments: list[_Segment] = []
    widths: list[Path] = []
    starts: list[FloatArray] = []
    weights: list[tuple[Path, float]] = []
    for spec in tune:
        if spec.strip() == WEIGHTS:
            weights += _sentence_weights(ruleset)
            continue
        group, name = _variable_of(ruleset, spec)
        var = ruleset.variable(name)
        free, fixed = _positions(group, name, var, frozen)
        for seg in _segments(var.range, free, fixed, symmetric):
            segments.append(seg)
            values = np.array([_get(ruleset, s[0]) for s in seg.slots])
            starts.append(seg.encode(values))
        for term_name, term in var.terms.items():
            if (group, name, term_name) in frozen:
                continue
            for f in _WIDTHS.get(term.type, ()):
                widths.append((group, name, "terms", term_name, f))
                starts.append(np.array([math.log(getattr(term, f))]))
    starts += [np.array([_logit(_clip_weight(w))]) for _, w in weights]
    if not starts:
        raise ValueError(f"nothing to tune in {list(tune)} (no free term numbers)")
    return Parameterisation(
        ruleset, tuple(segments), tuple(widths), np.concatenate(starts), tuple(weights)
    )


def _sentence_weights(ruleset: Ruleset) -> list[tuple[Path, float]]:
    found: list[tuple[Path, float]] = []
    for i, sentence in enumerate(ruleset.rules.sentences):
        match = sentence_weight(sentence)
        if match is not None:
            found.append((("rules", "list", i, WEIGHT), float(match.group(1))))
    if not found:
        raise ValueError("--tune rules.weights: no rule sentence ends in 'with WEIGHT'")
    return found


def _clip_weight(w: float) -> float:
    return min(max(w, 1e-3), 1.0 - 1e-3)


def _logit(w: float) -> float:
    return math.log(w / (1.0 - w))


def _variables(ruleset: Ruleset) -> dict[str, dict[str, Any]]:
    return {g: {n: v.terms for n, v in getattr(ruleset, g).items()} for g in ("inputs", "outputs")}


def _variable_of(ruleset: Ruleset, spec: str) -> tuple[str, str]:
    try:
        return tune_target(spec, _variables(ruleset))
    except ValueError as exc:
        form = str(exc).startswith("expected")
        raise ValueError(f"--tune: {exc}" if form else f"--tune {spec}: {exc}") from None


def _term_of(ruleset: Ruleset, spec: str) -> tuple[str, str, str]:
    try:
        return freeze_target(spec, _variables(ruleset))
    except ValueError as exc:
        form = str(exc).startswith("expected")
        raise ValueError(f"--freeze: {exc}" if form else f"--freeze {spec}: {exc}") from None


def _positions(
    group: str, name: str, var: Any, frozen: set[tuple[str, str, str]]
) -> tuple[dict[float, list[Path]], set[float]]:
    """Free values (with their slots) and fixed values of one variable's term positions."""
    lo, hi = var.range
    free: dict[float, list[Path]] = {}
    fixed: set[float] = set()
    for term_name, term in var.terms.items():
        base: Path = (group, name, "terms", term_name)
        if term.type == "points":
            slots = [(*base, "points", k, 0) for k in range(len(term.points))]
            numbers = [p[0] for p in term.points]
        else:
            fields = _POSITIONS.get(term.type, ())
            slots = [(*base, f) for f in fields]
            numbers = [float(getattr(term, f)) for f in fields]
        for slot, v in zip(slots, numbers, strict=True):
            key = round(v, 12) if math.isfinite(v) else v
            if (group, name, term_name) in frozen or not (lo < v < hi):
                fixed.add(key)
            else:
                free.setdefault(key, []).append(slot)
    for key in fixed:
        free.pop(key, None)
    return free, fixed


def _segments(
    span: tuple[float, float], free: dict[float, list[Path]], fixed: set[float], symmetric: bool
) -> list[_Segment]:
    lo, hi = span
    centre = 0.5 * (lo + hi)
    values = sorted(free)
    mirrored = symmetric and _is_symmetric(values, fixed, lo, hi, centre)
    mirror_of: dict[float, tuple[Path, ...]] = {}
    if mirrored:
        upper = [v for v in values if v > centre + 1e-12]
        mirror_of = {v: tuple(free[_nearest(values, 2 * centre - v)]) for v in upper}
        values = upper
        fixed = fixed | {round(centre, 12)}
    cuts = sorted({lo, hi} | {f for f in fixed if math.isfinite(f) and lo <= f <= hi})
    if mirrored:
        cuts = [c for c in cuts if c >= centre - 1e-12]
    every = np.diff(np.array(sorted(set(cuts) | set(values))))
    min_gap = 0.01 * float(every.min()) if len(every) else 0.0
    out = []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        inside = [v for v in values if a < v < b]
        if inside:
            out.append(
                _Segment(
                    a, b, tuple(tuple(free[v]) for v in inside),
                    tuple(mirror_of.get(v, ()) for v in inside), centre, min_gap, tuple(inside),
                )
            )
    return out


def _is_symmetric(values: list[float], fixed: set[float], lo: float, hi: float, c: float) -> bool:
    finite = [v for v in (*values, *fixed) if math.isfinite(v)]
    tol = 1e-9 * (hi - lo)
    return all(any(abs(2 * c - v - w) <= tol for w in finite) for v in finite) and all(
        any(abs(2 * c - v - w) <= tol for w in values) for v in values
    )


def _nearest(values: list[float], target: float) -> float:
    return min(values, key=lambda v: abs(v - target))


def _get(ruleset: Ruleset, path: Path) -> float:
    node: Any = ruleset.to_data()
    for part in path:
        node = node[part]
    return float(node)


def _set(data: Any, path: Path, value: float) -> None:
    if path[-1] == WEIGHT:
        sentences = data["rules"]["list"]
        match = sentence_weight(sentences[path[2]])
        assert match is not None  # found by _sentence_weights
        text = sentences[path[2]]
        sentences[path[2]] = text[: match.start(1)] + repr(value) + text[match.end(1) :]
        return
    node = data
    for part in path[:-1]:
        node = node[part]
    if isinstance(node, tuple):
        raise TypeError(f"cannot set {path}")
    node[path[-1]] = value
