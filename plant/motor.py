"""Armature circuits of the two permanent-magnet DC joint motors (the "ED" of RLED).

Per joint ``i`` (diagonal motor matrices, as in the paper)::

    L_i İ_i + R_i I_i + N_i K_e,i q̇_i + u_d,i = u_i,        τ_i = N_i K_T,i I_i

with ``I`` the armature current [A], ``u`` the amplifier voltage [V], ``u_d`` a voltage
disturbance [V], ``q̇`` the *joint* velocity [rad/s] (the motor turns ``N`` times faster, hence the
back-EMF ``N K_e q̇``) and ``τ`` the joint torque after the gear [N m]. Electrical power
``u·I − R‖I‖²`` becomes mechanical power ``τ·q̇`` exactly when ``K_e = K_T`` in SI units.

Default numbers are ours (the paper publishes none): gear ratios ``N = (107.815, 53.7063)`` of the
PUMA 560 joints 2 and 3 (Armstrong, Khatib & Burdick 1986; Corke & Armstrong-Hélouvry 1994),
``K_T = K_e = 0.26`` N m/A, ``R = 1.6`` Ω, ``L = 4.8`` mH (electrical pole ``R/L ≈ 333`` 1/s).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import numpy.typing as npt

from fuzzyrled.errors import Issue
from fuzzyrled.types import FloatArray
from plant.arm import _pair_issues, _scalar_issues, as_joint_array, check_parameters, joint_rows
from plant.params import MotorRecord, motor_record

__all__ = ["Motors"]


@dataclass(frozen=True)
class Motors:
    """Parameters of the two joint motors and their armature dynamics as pure functions.

    Parameters
    ----------
    gear : tuple of float
        Gear ratios ``N`` [-] (motor turns per joint turn).
    kt : tuple of float
        Torque constants ``K_T`` [N m/A] (motor side).
    ke : tuple of float
        Back-EMF constants ``K_e`` [V s/rad] (motor side).
    resistance : tuple of float
        Armature resistances ``R`` [Ω].
    inductance : tuple of float
        Armature inductances ``L`` [H].
    voltage_limit : float or None
        Amplifier saturation ``|u| ≤ voltage_limit`` [V]; ``None`` for none.
    current_limit : float or None
        Current limit [A]; not applied by the motors themselves: the controller clips its
        desired current ``I_d`` to it (and its voltage to ``voltage_limit``).

    Raises
    ------
    fuzzyrled.errors.RulesetError
        Listing every invalid field.

    Examples
    --------
    >>> m = Motors()
    >>> m.torque([1.0, 1.0]).round(4)
    array([28.0319, 13.9636])
    >>> m.electrical_pole
    array([333.33333333, 333.33333333])
    """

    gear: tuple[float, float] = (107.815, 53.7063)
    kt: tuple[float, float] = (0.26, 0.26)
    ke: tuple[float, float] = (0.26, 0.26)
    resistance: tuple[float, float] = (1.6, 1.6)
    inductance: tuple[float, float] = (4.8e-3, 4.8e-3)
    voltage_limit: float | None = None
    current_limit: float | None = None

    def __post_init__(self) -> None:
        issues: list[Issue] = []
        for name in ("gear", "kt", "ke", "resistance", "inductance"):
            issues += _pair_issues(name, getattr(self, name), positive=True)
        for name in ("voltage_limit", "current_limit"):
            value = getattr(self, name)
            if value is not None:
                issues += _scalar_issues(name, value, positive=True)
        check_parameters(issues)

    @cached_property
    def record(self) -> MotorRecord:
        """The kernels' record of these motors (:func:`plant.params.motor_record`), built once.

        Examples
        --------
        >>> Motors(voltage_limit=24.0).record.voltage_limit
        24.0
        """
        return motor_record(self)

    def torque(self, current: npt.ArrayLike) -> FloatArray:
        """Joint torque ``τ = N K_T I``.

        Parameters
        ----------
        current : array_like, shape (..., 2)
            Armature currents [A].

        Returns
        -------
        ndarray, shape (..., 2)
            [N m].

        Examples
        --------
        >>> Motors(gear=(10.0, 5.0), kt=(0.5, 0.5)).torque([2.0, -2.0])
        array([10., -5.])
        """
        from plant.kernels import batch

        shape, (current_rows,) = joint_rows(as_joint_array(current, "current"))
        out = np.empty((len(current_rows), 2))
        batch.torque(self.record, current_rows, out)
        return out.reshape(*shape, 2)

    def current_rate(
        self,
        current: npt.ArrayLike,
        qd: npt.ArrayLike,
        voltage: npt.ArrayLike,
        u_d: npt.ArrayLike = 0.0,
    ) -> FloatArray:
        """Armature current derivative ``İ = (u − u_d − R I − N K_e q̇) / L``.

        The voltage is used as given (the controller applies the amplifier's ``voltage_limit``).

        Parameters
        ----------
        current : array_like, shape (..., 2)
            Armature currents [A].
        qd : array_like, shape (..., 2)
            Joint velocities [rad/s].
        voltage : array_like, shape (..., 2)
            Applied voltages [V].
        u_d : array_like, shape (..., 2) or scalar
            Voltage disturbance [V].

        Returns
        -------
        ndarray, shape (..., 2)
            [A/s].

        Examples
        --------
        >>> m = Motors(gear=(10.0, 10.0), ke=(0.1, 0.1), resistance=(2.0, 2.0),
        ...            inductance=(0.5, 0.5))
        >>> m.current_rate([1.0, 0.0], [2.0, 0.0], [6.0, 1.0])
        array([4., 2.])
        """
        from plant.kernels import batch

        shape, (current_rows, qd_rows, voltage_rows, u_d_rows) = joint_rows(
            as_joint_array(current, "current"), as_joint_array(qd, "qd"),
            as_joint_array(voltage, "voltage"), as_joint_array(u_d, "u_d", allow_scalar=True),
        )  # fmt: skip
        out = np.empty((len(current_rows), 2))
        batch.current_rate(self.record, current_rows, qd_rows, voltage_rows, u_d_rows, out)
        return out.reshape(*shape, 2)

    def scaled(
        self,
        *,
        resistance: float = 1.0,
        inductance: float = 1.0,
        ke: float = 1.0,
        kt: float = 1.0,
    ) -> Motors:
        """Return a copy with ``R``, ``L``, ``K_e``, ``K_T`` multiplied by the given factors.

        Meant for the controller's nominal model (e.g. ``resistance=1.1`` for +10 %); gear and
        limits are kept.

        Parameters
        ----------
        resistance, inductance, ke, kt : float
            Positive factors [-].

        Returns
        -------
        Motors

        Examples
        --------
        >>> Motors().scaled(inductance=2.0).inductance
        (0.0096, 0.0096)
        """

        def times(pair: tuple[float, float], factor: float) -> tuple[float, float]:
            return (float(pair[0]) * factor, float(pair[1]) * factor)

        return replace(
            self,
            resistance=times(self.resistance, resistance),
            inductance=times(self.inductance, inductance),
            ke=times(self.ke, ke),
            kt=times(self.kt, kt),
        )

    @cached_property
    def electrical_pole(self) -> FloatArray:
        """Open-loop electrical pole ``R / L`` per joint [1/s], shape (2,).

        Examples
        --------
        >>> Motors(resistance=(2.0, 1.0), inductance=(0.01, 0.01)).electrical_pole
        array([200., 100.])
        """
        out: FloatArray = _constant(self.resistance) / _constant(self.inductance)
        out.flags.writeable = False
        return out

    @cached_property
    def torque_constant(self) -> FloatArray:
        """Joint-side torque constant ``K_1 = N K_T`` per joint [N m/A], shape (2,).

        Examples
        --------
        >>> Motors(gear=(10.0, 5.0), kt=(0.5, 0.5)).torque_constant
        array([5. , 2.5])
        """
        out: FloatArray = _constant(self.gear) * _constant(self.kt)
        out.flags.writeable = False
        return out

    @cached_property
    def emf_constant(self) -> FloatArray:
        """Joint-side back-EMF constant ``N K_e`` per joint [V s/rad], shape (2,).

        Examples
        --------
        >>> Motors(gear=(10.0, 5.0), ke=(0.5, 0.5)).emf_constant
        array([5. , 2.5])
        """
        out: FloatArray = _constant(self.gear) * _constant(self.ke)
        out.flags.writeable = False
        return out


def _constant(pair: tuple[float, float]) -> FloatArray:
    """A per-joint parameter as a read-only array of shape (2,) (computed once per object)."""
    out: FloatArray = np.asarray(pair, dtype=np.float64)
    out.flags.writeable = False
    return out
