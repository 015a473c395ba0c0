"""Baselines beside the paper's controller, run by the same closed loop (``controller.kind``).

Four controllers share the plant, the sensor and the harness (:class:`plant.loop.ClosedLoop`):

``paper``
    The fuzzy planner's force ``F_art`` realised by the robust two-step controller
    (:func:`plant.robust.control`): the paper's scheme.
``attraction_only``
    The same fuzzy table and controller, with the obstacle input forced to ``d = +δ`` (nothing
    sensed): the table's goal attraction alone, i.e. what happens without avoidance
    (:func:`plant.kernels.planner.forces`).
``apf``
    A classical analytic artificial potential field replaces the fuzzy planner
    (:class:`PotentialField`): a quadratic attractive potential in joint space and Khatib's
    repulsive potential on the closest point of each link to each obstacle, mapped to joint
    torques through that point's Jacobian; realised by the same robust controller.
``torque_only``
    The fuzzy planner, but a controller that ignores the motor dynamics: it computes the same
    desired current ``I_d`` and applies the static voltage ``u_e = R̂ I_d + N K̂_e q̇`` that would
    hold ``I = I_d`` in steady state -- no current loop, no ``η`` feedback, no ``L̂ İ_d``
    (:func:`torque_only_control`).

The gains of the potential field are ours (``controller.apf`` in a scenario, defaults in
:class:`plant.scenario.PotentialSpec`): ``k_att = (60, 25)`` N m/rad, close to the fuzzy
table's slope near the goal (level 1 of 4 at ``|e| = 0.3`` rad, i.e. ``F_max / 1.2`` per rad) and
below ``F_max`` over most of the paper's 165° swing; ``k_rep = 8`` N m³ makes the repulsion of an
obstacle ``ζ = 0.4`` m from a link point ~2 m from the base about ``F_max,1 = 150`` N m;
``ρ_0 = 1`` m.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from fuzzyrled.errors import InputError
from fuzzyrled.types import FloatArray
from plant.params import ApfRecord, apf_record

if TYPE_CHECKING:
    from plant.analysis import ArmLike
    from plant.obstacles import Obstacle
    from plant.robust import ControlOutput, NominalModel, RobustGains
    from plant.sections import PotentialSpec

__all__ = [
    "CONTROLLER_HELP",
    "PotentialField",
    "torque_only_control",
]

CONTROLLER_HELP = {
    "paper": "fuzzy planner + robust two-step controller (the paper's scheme)",
    "attraction_only": "the same with the obstacle input forced to +delta (no avoidance)",
    "apf": "analytic potential field (quadratic attraction, Khatib repulsion) + robust controller",
    "torque_only": "fuzzy planner, voltage u = R^ I_d + N K^_e qd (ignores the motor dynamics)",
}
"""One line per ``controller.kind``, for help texts."""


@dataclass(frozen=True, kw_only=True)
class PotentialField:
    """Artificial potential field in joint space with Khatib's repulsion on the links.

    Potential and force (``ρ_lk(q)`` the clearance between link ``l`` and obstacle ``k``, the
    surface-to-surface distance of :func:`plant.analysis.clearances`)::

        U(q) = ½ Σ_i k_att,i (q_i − q_d,i)²  +  Σ_{l,k: ρ_lk < ρ_0} ½ k_rep (1/ρ_lk − 1/ρ_0)²
        F_art = −∇U = −k_att (q − q_d) + Σ k_rep (1/ρ − 1/ρ_0) / ρ² · ∇ρ,     clipped to ±f_max

    The gradient of a clearance is that of the distance between the two closest points, so
    ``∇ρ = J_c(q)ᵀ n`` with ``J_c`` the Jacobian of the closest link point and ``n`` the unit
    normal from the obstacle to it (Khatib 1986's mapping of an operational-space force to the
    joints). It is evaluated as a central difference of the exact clearance (step
    ``step`` rad), which is that product for every obstacle shape (discs, segments, boxes);
    where the closest point jumps (a kink of ``ρ``) it is the mean of the two one-sided values.
    Obstacles that have not appeared (``ρ = inf``) and clearances beyond ``ρ_0`` contribute
    nothing; clearances below ``min_clearance`` (contact) count as ``min_clearance``.

    Parameters
    ----------
    k_att : tuple of float
        Attractive stiffness per joint [N m/rad], positive.
    k_rep : float
        Repulsive gain (Khatib's ``η``) [N m³], positive.
    influence : float
        Distance of influence ``ρ_0`` [m], positive.
    f_max : tuple of float
        Clip of the total force per joint [N m] (the fuzzy planner's ``F_max``: the same
        actuator budget), ``>= 0``.
    half_width : float
        Links' half-width ``d_a`` [m].
    min_clearance : float
        Floor of ``ρ`` [m], positive.
    step : float
        Central-difference step in ``q`` [rad].

    Raises
    ------
    fuzzyrled.errors.InputError
        A gain, distance or step that is not a positive finite number.

    Examples
    --------
    Far from every obstacle only the attraction acts:

    >>> from plant.arm import TwoLinkArm
    >>> field = PotentialField(k_att=(60.0, 25.0), k_rep=8.0, influence=1.0,
    ...                        f_max=(150.0, 60.0))
    >>> field.force(TwoLinkArm(), [0.5, 0.2], [0.0, 0.0], [], 0.0).tolist()
    [-30.0, -5.0]
    """

    k_att: tuple[float, float]
    k_rep: float
    influence: float
    f_max: tuple[float, float]
    half_width: float = 0.02
    min_clearance: float = 1e-3
    step: float = 1e-6

    def __post_init__(self) -> None:
        values = {
            "k_att": self.k_att,
            "k_rep": self.k_rep,
            "influence": self.influence,
            "min_clearance": self.min_clearance,
            "step": self.step,
        }
        for name, value in values.items():
            arr = np.asarray(value, dtype=float)
            if not (np.all(np.isfinite(arr)) and np.all(arr > 0.0)):
                raise InputError(
                    f"potential field: {name}: expected positive numbers, got {value!r}"
                )
        f_max = np.asarray(self.f_max, dtype=float)
        if f_max.shape != (2,) or not (np.all(np.isfinite(f_max)) and np.all(f_max >= 0.0)):
            raise InputError(
                f"potential field: f_max: expected two numbers >= 0 [N m], got {self.f_max!r}"
            )

    @classmethod
    def from_spec(
        cls, spec: PotentialSpec, *, f_max: tuple[float, float], half_width: float
    ) -> PotentialField:
        """Build from a scenario's ``controller.apf`` section.

        Examples
        --------
        >>> from plant.sections import PotentialSpec
        >>> PotentialField.from_spec(PotentialSpec(), f_max=(150.0, 60.0), half_width=0.02).k_rep
        8.0
        """
        return cls(
            k_att=spec.k_att,
            k_rep=spec.k_rep,
            influence=spec.influence,
            min_clearance=spec.min_clearance,
            f_max=f_max,
            half_width=half_width,
        )

    @cached_property
    def record(self) -> ApfRecord:
        """The kernels' record of this field (:func:`plant.params.apf_record`), built once."""
        return apf_record(self)

    def force(
        self,
        arm: ArmLike,
        q: npt.ArrayLike,
        q_goal: npt.ArrayLike,
        obstacles: Sequence[Obstacle],
        t: npt.ArrayLike,
    ) -> FloatArray:
        """``F_art = −∇U`` at ``q``, clipped to ``±f_max``.

        The kernel :func:`plant.kernels.planner.potential_force` (the simulator's ``apf``
        planner), called row by row.

        Parameters
        ----------
        arm : ArmLike
            Provides the link lengths [m].
        q : array_like, shape (..., 2)
            Joint angles [rad].
        q_goal : array_like, shape (2,)
            Goal ``q_d`` [rad].
        obstacles : sequence of Disc, Segment or Box
        t : array_like, shape (...)
            Times [s], broadcasting with ``q``'s leading axes.

        Returns
        -------
        ndarray, shape (..., 2)
            [N m].
        """
        from plant.analysis import obstacle_table, rows_of, sensor_record
        from plant.kernels import batch

        angles = np.asarray(q, dtype=float)
        if angles.ndim == 0 or angles.shape[-1] != 2:
            raise InputError(f"potential field: expected q of shape (..., 2), got {angles.shape}")
        goal = np.asarray(q_goal, dtype=float)
        if goal.shape != (2,):
            raise InputError(f"potential field: expected q_goal of shape (2,), got {goal.shape}")
        shape, q_rows, t_rows = rows_of(angles, np.asarray(t, dtype=float))
        out = np.empty((len(q_rows), 2))
        batch.potential_force(
            self.record, sensor_record(arm, self.half_width), obstacle_table(obstacles),
            (float(goal[0]), float(goal[1])), q_rows, t_rows, out,
        )  # fmt: skip
        return out.reshape(*shape, 2)


def torque_only_control(
    q: npt.ArrayLike,
    qd: npt.ArrayLike,
    current: npt.ArrayLike,
    i_d_filter_state: npt.ArrayLike,
    f_art: npt.ArrayLike,
    *,
    nominal: NominalModel,
    gains: RobustGains,
    q_goal: npt.ArrayLike | None = None,
) -> ControlOutput:
    """A controller that treats the current command as the torque: ``u_e = R̂ I_d + N K̂_e q̇``.

    The desired current ``I_d`` is the paper's (eq. 18–21, :func:`plant.robust.control`, with
    ``f̂_1``, ``K_D a``, ``F_art`` and ``γ_1``); the voltage is the static armature equation
    solved for ``I = I_d`` with the nominal ``R̂`` and ``K̂_e``: no current loop (``K_P``, ``γ_2``,
    the coupling term) and no inductive term ``L̂ İ_d``. On the RLED plant the current then lags
    ``I_d`` by the electrical time constant ``L/R`` and settles at ``(R̂/R) I_d`` minus the
    back-EMF error. ``eta`` is still reported (``I_d − I``); ``gamma2`` is 0.

    Parameters
    ----------
    q, qd, current, i_d_filter_state, f_art
        As for :func:`plant.robust.control` (shapes ``(..., 2)``).
    nominal : NominalModel
        The controller's model (its ``R̂``, ``K̂_e`` and voltage limit are used).
    gains : RobustGains
        Gains (``K_D``, ``ρ_1``, ``ε_1``, tracking, filter).
    q_goal : array_like, optional
        Goal [rad], required with tracking.

    Returns
    -------
    ControlOutput

    Examples
    --------
    >>> from plant.arm import TwoLinkArm
    >>> from plant.motor import Motors
    >>> from plant.robust import NominalModel, RobustGains
    >>> nominal = NominalModel(TwoLinkArm(), Motors())
    >>> out = torque_only_control([0.3, 0.2], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0],
    ...                           nominal=nominal, gains=RobustGains())
    >>> bool(np.allclose(out.voltage, 1.6 * out.i_d))
    True
    """
    from plant.robust import RobustController

    controller = RobustController(nominal, gains, kind="torque_only")
    return controller(q, qd, current, i_d_filter_state, f_art, q_goal=q_goal)
