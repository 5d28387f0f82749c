"""Impedance laws of Section 3: foot impedance (Eqs. 11-12), base impedance (Eqs. 18-19).

All quantities are 3-vectors over the sagittal task coordinates ``(x, z, pitch)`` with diagonal
impedance matrices, SI units (m, rad, N, N m).

Discrete time. The controller runs at period ``T`` and holds the torque, i.e. the task
acceleration, over the period. Evaluating Eq. 12 explicitly from the state at the tick gives
the velocity update ``e_dot(k+1) = (1 - T B/M) e_dot(k) + ...``, which diverges once
``B T / M > 2``; with the damping raised to 50x critical (``B = 100 sqrt(M K)``) that happens
for ``sqrt(K/M) > 1 / (50 T)``, i.e. 20 rad/s at 1 kHz. :func:`impedance_acceleration`
therefore solves Eq. 11 *at the end of the
period* (backward Euler): ``M a + B (e_dot + T a) + K (e + T e_dot + T^2 a) = f_ext - f_0``,
which is stable for every positive ``M, B, K`` and reduces to Eq. 12 as ``T -> 0``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from math import sqrt
from typing import Sequence

import numpy as np


@dataclass(frozen=True)
class Impedance:
    """Diagonal desired impedance ``M e_dd + B e_d + K e = f`` over (x, z, pitch).

    Attributes
    ----------
    mass : tuple of 3 float
        Desired mass / inertia [kg, kg, kg m^2].
    stiffness : tuple of 3 float
        [N/m, N/m, N m/rad].
    damping_ratio : tuple of 3 float
        Ratio to critical damping; ``B = 2 zeta sqrt(M K)``.
    """

    mass: tuple[float, float, float]
    stiffness: tuple[float, float, float]
    damping_ratio: tuple[float, float, float]

    def __post_init__(self) -> None:
        for name in ('mass', 'stiffness', 'damping_ratio'):
            values = getattr(self, name)
            if len(values) != 3:
                raise ValueError(f'Impedance.{name} needs 3 values (x, z, pitch), got {values!r}')
            for v in values:
                if not (0.0 <= float(v) < 1e9) or (name == 'mass' and float(v) <= 0.0):
                    raise ValueError(f'Impedance.{name} must be finite and '
                                     f"{'positive' if name == 'mass' else '>= 0'}, got {values!r}")

    @property
    def damping(self) -> np.ndarray:
        """``B = 2 zeta sqrt(M K)``, shape (3,) [N s/m, N s/m, N m s/rad]."""
        return np.array(self.damping_values)

    @cached_property
    def damping_values(self) -> tuple[float, float, float]:
        """``B`` as plain floats (computed once: the control tick reads it)."""
        b = tuple(2.0 * float(z) * sqrt(float(m) * float(k)) for m, k, z in
                  zip(self.mass, self.stiffness, self.damping_ratio))
        return b[0], b[1], b[2]

    def implicit_gains(self, period: float) -> tuple[tuple[float, ...], ...]:
        """``(M, B, K, 1 / (M + T B + T^2 K))`` per axis for :func:`impedance_acceleration`."""
        cache = self.__dict__.setdefault('_gains', {})
        gains = cache.get(period)
        if gains is None:
            gains = tuple((float(m), b, float(k), 1.0 / (m + period * b + period * period * k))
                          for m, b, k in zip(self.mass, self.damping_values, self.stiffness))
            cache[period] = gains
        return gains

    def with_damping_ratio(self, zeta: tuple[float, float, float]) -> 'Impedance':
        """The same mass and stiffness with another damping ratio (the modulation)."""
        return Impedance(self.mass, self.stiffness, zeta)


def impedance_acceleration(imp: Impedance, error: Sequence[float], error_rate: Sequence[float],
                           force_error: Sequence[float], reference_acceleration: Sequence[float],
                           period: float) -> tuple[float, float, float]:
    """Task acceleration realising the impedance of Eq. 11 over one control period (Eq. 12).

    Parameters
    ----------
    imp : Impedance
    error : sequence of 3 float
        ``x - x_d`` [m, m, rad].
    error_rate : sequence of 3 float
        ``x_dot - x_dot_d``.
    force_error : sequence of 3 float
        Right-hand side of Eq. 11: measured external force on the foot minus the reference
        force ``f_0`` [N, N, N m].
    reference_acceleration : sequence of 3 float
        ``x_dd_d`` (Eq. 12 keeps it; Eq. 13 sets it to zero).
    period : float
        Control period ``T`` [s]; ``0`` gives the continuous-time Eq. 12.

    Returns
    -------
    tuple of 3 float
        ``x_dd``: the commanded task acceleration (plain floats: a control-tick hot path).
    """
    t = period
    out = []
    for (_, b, k, inv), e, ed, f, a in zip(imp.implicit_gains(period), error, error_rate,
                                           force_error, reference_acceleration):
        out.append(a + (f - b * ed - k * (e + t * ed)) * inv)
    return out[0], out[1], out[2]


def explicit_impedance_acceleration(imp: Impedance, error: np.ndarray, error_rate: np.ndarray,
                                    force_error: np.ndarray,
                                    reference_acceleration: np.ndarray) -> np.ndarray:
    """Eq. 12 evaluated explicitly at the tick (kept to show why it is not used at zeta = 50)."""
    m = np.asarray(imp.mass)
    return reference_acceleration + (force_error - imp.damping * error_rate
                                     - np.asarray(imp.stiffness) * error) / m


def base_impedance_acceleration(imp: Impedance, error: Sequence[float],
                                error_rate: Sequence[float],
                                reference_acceleration: Sequence[float],
                                period: float) -> tuple[float, float, float]:
    """Desired base-link acceleration ``a_0`` of Eq. 19 (Eq. 18 has no external force term)."""
    return impedance_acceleration(imp, error, error_rate, (0.0, 0.0, 0.0),
                                  reference_acceleration, period)


def critically_damped(mass: tuple[float, float, float],
                      natural_frequency: tuple[float, float, float],
                      zeta: float = 1.0) -> Impedance:
    """An impedance from its mass and natural frequency ``omega_n = sqrt(K/M)`` [rad/s]."""
    stiffness = tuple(m * w * w for m, w in zip(mass, natural_frequency))
    return Impedance(tuple(mass), stiffness, (zeta, zeta, zeta))
