"""Foot force sensor model: noise and delay on what the sensors report, never on the physics.

The simulator's :class:`~biped_sim.simulator.ContactReading` is the pads' exact state. A real
robot's load cells report it late and noisy; :class:`ForceSensor` turns the exact reading of
control tick ``k`` into what such a sensor reports at that tick:

* **delay** ``delay_ms``: the force channels show the exact values of tick
  ``k - d``, ``d = round(delay_ms / control period)`` whole ticks (a 1 kHz loop reads a sample at
  its ticks only); before tick ``d`` they hold the first reading;
* **noise** ``noise_n`` (sigma, N): independent zero-mean Gaussian noise on each of the four pad
  load cells (heel, toe of each foot) and on each foot's shear (horizontal) force, drawn afresh
  every tick from a generator seeded by ``seed``; each foot's wrench is what its noisy cells
  imply (``f_z`` += heel + toe noise, ``m_y`` += ``lever_m`` (heel - toe noise), ``f_x`` += shear
  noise), so the wrench and the load cells stay one consistent reading.

The force channels are ``vertical_force``, ``horizontal_force``, ``wrench`` and
``eq4_moment``: what the gait-phase detector (``/foot_contacts`` loads) and the controller
(``/l_foot/wrench``, ``/r_foot/wrench``) read. The pad compression and its rate are the
simulation's ground truth (no sensor measures them) and stay exact, so an analysis counts a
bounce from the pads themselves, not from sensor noise. With both at 0 (the default) a reading
passes through unchanged (the same object): nothing changes bit for bit. No rclpy import.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from biped_sim.simulator import ContactReading

LEGS = ('left', 'right')


@dataclass(frozen=True)
class SensorParams:
    """Foot force sensor imperfections (SI units except the delay in ms)."""

    noise_n: float = 0.0     #: sigma of each pad load cell and foot shear reading [N]
    delay_ms: float = 0.0    #: transport delay of the force readings [ms]
    seed: int = 0            #: seed of the noise generator (a run is repeatable bit for bit)

    def __post_init__(self) -> None:
        for name in ('noise_n', 'delay_ms'):
            value = getattr(self, name)
            if not (0.0 <= value < 1e6):
                raise ValueError(f'SensorParams.{name} must be >= 0 and finite, got {value!r}')
        if not (0 <= self.seed < 2 ** 63):
            raise ValueError(f'SensorParams.seed must be in [0, 2^63), got {self.seed!r}')


def delay_ticks(delay_ms: float, control_period_s: float) -> int:
    """The delay in whole control ticks, ``round(delay_ms / 1000 / T)``."""
    return int(round(delay_ms * 1e-3 / control_period_s))


class ForceSensor:
    """Stateful sensor model: call :meth:`read` once per control tick, in tick order.

    Parameters
    ----------
    params : SensorParams
    control_period_s : float
        Time between readings [s].
    lever_m : float
        Heel and toe cell distance from the sole centre (half the foot length) [m].
    """

    def __init__(self, params: SensorParams, control_period_s: float,
                 lever_m: float = 0.05) -> None:
        self.params = params
        self.delay = delay_ticks(params.delay_ms, control_period_s)
        self.lever_m = float(lever_m)
        self.ideal = params.noise_n == 0.0 and self.delay == 0
        self._rng = np.random.Generator(np.random.PCG64(params.seed))
        self._history: deque[ContactReading] = deque(maxlen=self.delay + 1)
        self._k: int | None = None
        self._out: ContactReading | None = None

    def read(self, k: int, exact: ContactReading) -> ContactReading:
        """What the sensors report at tick ``k`` given the ``exact`` reading of that tick.

        A second call for the same ``k`` (a state published again) returns the same reading
        without drawing new noise.
        """
        if self.ideal:
            return exact
        if k == self._k and self._out is not None:
            return self._out
        self._k = k
        self._history.append(exact)
        late = self._history[0]   # tick k - delay, or the first reading while filling
        out = replace(exact, vertical_force=late.vertical_force.copy(),
                      horizontal_force=late.horizontal_force.copy(),
                      wrench={leg: late.wrench[leg].copy() for leg in LEGS},
                      eq4_moment=None if late.eq4_moment is None else late.eq4_moment.copy())
        sigma = self.params.noise_n
        if sigma > 0.0:
            n = self._rng.normal(0.0, sigma, 6)   # l_heel, l_toe, r_heel, r_toe, l_shear, r_shear
            out.vertical_force += n[:4]
            out.horizontal_force += n[4:]
            for i, leg in enumerate(LEGS):
                heel, toe = n[2 * i], n[2 * i + 1]
                out.wrench[leg] += (n[4 + i], heel + toe, self.lever_m * (heel - toe))
                if out.eq4_moment is not None:
                    out.eq4_moment[i] += self.lever_m * (heel - toe)
        self._out = out
        return out
