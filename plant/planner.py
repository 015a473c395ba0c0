"""The fuzzy planner: per-joint artificial forces from signed obstacle distances and goal errors.

Each joint ``i`` has a compiled fuzzy controller (usually the same object for both joints: the
paper's 30-rule table) with two inputs, the signed distance ``d_i`` [m] to the nearest sensed
obstacle (:func:`plant.sensing.sense`) and the goal error ``e_i = q_i − q_d,i`` [rad], and one
output in ``[−1, 1]``, scaled by the joint's ``F_max`` [N m]::

    F_art,i = F_max,i · ctl_i({d: d_i, e: e_i})[F]

A positive force turns the joint counter-clockwise ("left"). The simulator's kernels read each
joint's table through :meth:`FuzzyPlanner.table` (:meth:`fuzzyrled.engine.Controller.table`, the
paper's ruleset qualifies); a planner whose controllers have none (another ruleset, a stand-in)
is evaluated through :meth:`FuzzyPlanner.__call__` between kernel calls.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np
import numpy.typing as npt

from fuzzyrled.errors import InputError, suggest
from fuzzyrled.types import FloatArray

if TYPE_CHECKING:
    from fuzzyrled.model import Ruleset
    from fuzzyrled.table import Table

__all__ = ["FuzzyPlanner", "PointController"]


class PointController(Protocol):
    """What the planner needs of a controller: a batch call on named 1-D input arrays.

    :class:`fuzzyrled.engine.Controller` qualifies; so does any stand-in with this call shape.
    """

    def __call__(self, inputs: Mapping[str, npt.ArrayLike], /) -> Mapping[str, FloatArray]:
        """Evaluate on 1-D arrays of equal length N; return an array of shape (N,) per output."""
        ...


def _check_names(ctl: PointController, inputs: Sequence[str], output: str) -> None:
    """Check the controller's declared variable names, when it declares any.

    The message says what the planner needs (inputs ``d`` and ``e``, an output ``F``, or the
    names given), what the ruleset has, and what it lacks.
    """
    declared_in = getattr(ctl, "inputs", None)
    declared_out = getattr(ctl, "outputs", None)
    lacks = []
    missing_in = [n for n in inputs if isinstance(declared_in, tuple) and n not in declared_in]
    if missing_in:
        hints = "".join(suggest(n, declared_in or ()) for n in missing_in[:1])
        lacks.append(f"input{'s' * (len(missing_in) > 1)} {' and '.join(missing_in)}{hints}")
    if isinstance(declared_out, tuple) and output not in declared_out:
        lacks.append(f"output {output}{suggest(output, declared_out)}")
    if not lacks:
        return
    ruleset = getattr(ctl, "ruleset", None)
    name = getattr(ruleset, "name", None)
    has = []
    if isinstance(declared_in, tuple):
        has.append(f"inputs {', '.join(declared_in) or '(none)'}")
    if isinstance(declared_out, tuple):
        has.append(f"outputs {', '.join(declared_out) or '(none)'}")
    raise InputError(
        f"planner: {f'ruleset {name!r}' if name else 'the controller'} cannot be the planner: "
        f"the planner needs inputs {inputs[0]} (signed obstacle distance [m]) and {inputs[1]} "
        f"(goal error [rad]) and an output {output} (joint force, scaled by f_max); "
        f"it has {' and '.join(has)}, so it lacks {' and '.join(lacks)}"
    )


@dataclass(frozen=True)
class FuzzyPlanner:
    """Artificial joint forces from one fuzzy controller per joint.

    Parameters
    ----------
    controllers : tuple of two PointController
        Controller of joint 1 and of joint 2 (may be the same object).
    f_max : tuple of float
        Output scale per joint ``F_max`` [N m], ``>= 0``. Ours: ``(150, 60)``.
    d_input, e_input, output : str
        Names of the distance input, the error input and the force output in the ruleset.

    Raises
    ------
    fuzzyrled.errors.InputError
        ``f_max`` not two finite numbers ``>= 0``; a name the controller does not declare.

    Examples
    --------
    A stand-in controller whose output is ``−e`` clipped to ``[−1, 1]``:

    >>> class Spring:
    ...     def __call__(self, inputs):
    ...         return {"F": np.clip(-np.asarray(inputs["e"], float), -1, 1)}
    >>> planner = FuzzyPlanner(controllers=(Spring(), Spring()), f_max=(150.0, 60.0))
    >>> planner(d=[2.8, 2.8], e=[0.5, -2.0]).tolist()
    [-75.0, 60.0]
    """

    controllers: tuple[PointController, PointController]
    f_max: tuple[float, float]
    d_input: str = "d"
    e_input: str = "e"
    output: str = "F"

    def __post_init__(self) -> None:
        if len(self.controllers) != 2:
            raise InputError(
                f"planner: expected one controller per joint (2), got {len(self.controllers)}"
            )
        try:
            scale = tuple(float(v) for v in self.f_max)
        except (TypeError, ValueError):
            raise InputError(
                f"planner: f_max: expected two numbers [N m], got {self.f_max!r}"
            ) from None
        if len(scale) != 2 or not all(math.isfinite(v) and v >= 0.0 for v in scale):
            raise InputError(
                f"planner: f_max: expected two finite numbers >= 0 [N m], got {self.f_max!r}"
            )
        object.__setattr__(self, "f_max", scale)  # normalised input of a frozen dataclass
        object.__setattr__(self, "controllers", tuple(self.controllers))
        for ctl in self.controllers[: 1 if self.shared else 2]:
            _check_names(ctl, (self.d_input, self.e_input), self.output)

    def table(self, joint: int) -> Table | None:
        """Joint ``joint``'s table (``d`` the row input) for the kernels, or None.

        None when its controller is not a compiled :class:`fuzzyrled.engine.Controller` with a
        table, or its output's no-fire policy is ``hold`` or ``error`` (which need the caller).

        Examples
        --------
        >>> planner = FuzzyPlanner.from_ruleset("rled_avoidance", f_max=(150.0, 60.0))
        >>> planner.table(0).row_breakpoints.tolist()[:3]
        [-1.8, -1.0, -0.4]
        """
        from fuzzyrled.engine import Controller

        ctl = self.controllers[joint]
        if not isinstance(ctl, Controller) or not ctl.factorised:
            return None
        table = ctl.table(self.output, row=self.d_input)
        return None if table.no_fire_hold or table.no_fire_error else table

    @property
    def shared(self) -> bool:
        """Whether both joints use the same controller object (one call per evaluation)."""
        return self.controllers[0] is self.controllers[1]

    def __call__(self, d: npt.ArrayLike, e: npt.ArrayLike) -> FloatArray:
        """Artificial forces for a batch of sensor readings and goal errors.

        Parameters
        ----------
        d : array_like, shape (..., 2)
            Signed distance per joint [m] (negative: obstacle on the left).
        e : array_like, shape (..., 2)
            Goal error per joint ``q − q_d`` [rad].

        Returns
        -------
        ndarray, shape (..., 2)
            ``F_art`` [N m], the broadcast batch shape of ``d`` and ``e``.

        Raises
        ------
        fuzzyrled.errors.InputError
            When the last axis is not of length 2 or the shapes do not broadcast (and whatever
            the controller raises, e.g. for non-finite inputs).

        Examples
        --------
        >>> class Half:
        ...     def __call__(self, inputs):
        ...         return {"F": np.full(np.shape(inputs["d"]), 0.5)}
        >>> planner = FuzzyPlanner(controllers=(Half(), Half()), f_max=(10.0, 2.0))
        >>> planner([[0, 0]] * 3, [0, 0]).shape
        (3, 2)
        """
        dist = np.asarray(d, dtype=float)
        err = np.asarray(e, dtype=float)
        if dist.shape[-1:] != (2,) or err.shape[-1:] != (2,):
            raise InputError(
                f"planner: expected d and e of shape (..., 2), got {dist.shape} and {err.shape}"
            )
        if dist.shape != err.shape:
            try:
                dist, err = np.broadcast_arrays(dist, err)
            except ValueError:
                raise InputError(
                    f"planner: shapes of d {dist.shape} and e {err.shape} do not broadcast"
                ) from None
        shape = dist.shape
        pairs_d, pairs_e = dist.reshape(-1, 2), err.reshape(-1, 2)
        if self.shared:  # joint 1's points, then joint 2's (a controller may hold values)
            n = pairs_d.shape[0]
            values = self._evaluate(0, pairs_d.T.reshape(-1), pairs_e.T.reshape(-1))
            raw = values.reshape(2, n).T
        else:
            raw = np.stack([self._evaluate(j, pairs_d[:, j], pairs_e[:, j]) for j in (0, 1)], -1)
        force: FloatArray = (raw * np.asarray(self.f_max)).reshape(shape)
        return force

    def _evaluate(self, joint: int, d: FloatArray, e: FloatArray) -> FloatArray:
        outputs = self.controllers[joint]({self.d_input: d, self.e_input: e})
        values: FloatArray = np.asarray(outputs[self.output], dtype=np.float64).reshape(-1)
        if values.shape[0] != d.shape[0]:
            raise InputError(
                f"planner: controller of joint {joint + 1} returned {values.shape[0]} values "
                f"for {d.shape[0]} points"
            )
        return values

    @classmethod
    def from_ruleset(
        cls,
        ruleset_or_path: Ruleset | str | os.PathLike[str],
        *,
        f_max: Sequence[float],
        d_input: str = "d",
        e_input: str = "e",
        output: str = "F",
    ) -> FuzzyPlanner:
        """Compile one ruleset and use it for both joints.

        Parameters
        ----------
        ruleset_or_path : Ruleset, str or path-like
            A validated ruleset model, a ruleset file, or the name of a built-in ruleset.
        f_max : sequence of two float
            Output scale per joint [N m].
        d_input, e_input, output : str
            Variable names in the ruleset.

        Returns
        -------
        FuzzyPlanner
            Whose two controllers are the same compiled object.

        Raises
        ------
        fuzzyrled.errors.RulesetError
            The file is invalid.
        fuzzyrled.errors.FuzzyError
            Neither a file nor a built-in ruleset of that name.

        Examples
        --------
        >>> planner = FuzzyPlanner.from_ruleset("rled_avoidance", f_max=(150.0, 60.0))
        >>> planner.shared
        True
        """
        import fuzzyrled
        from fuzzyrled.io import formats

        if isinstance(ruleset_or_path, (str, os.PathLike)):
            path = Path(ruleset_or_path)
            if path.is_file():
                ruleset = formats.load(path)  # any format, by extension
            else:
                ruleset = fuzzyrled.load_builtin(str(ruleset_or_path))
        else:
            ruleset = ruleset_or_path
        ctl = fuzzyrled.compile(ruleset)
        pair = tuple(f_max)
        return cls(
            controllers=(ctl, ctl),
            f_max=pair,  # type: ignore[arg-type]  # validated in __post_init__
            d_input=d_input,
            e_input=e_input,
            output=output,
        )
