"""Gait pattern of Section 4: footsteps, swing-foot references and a ZMP-feasible base trajectory.

The robot starts standing on both feet, lifts the first leg (left) and walks: the first gait moves
the foot ``first_step_length_m`` in ``first_swing_s``; from the second gait the stride, the foot
lift height and the period are twice those of the first (the paper's text). Each strike is followed
by ``weight_acceptance_s`` of weight acceptance before the other leg lifts.

The base trajectory comes from preview control of the ZMP (``zmp.py``): the ZMP reference sits
at the stance sole centre in single support and moves to the new sole during weight acceptance,
so the stance foot (0.1 m long) is never asked to tip. The centre of mass is mapped to the base
(hip) with the leg masses at their planned positions. See ``docs/gait.md``.
"""

from __future__ import annotations

import functools
from bisect import bisect_right
from dataclasses import dataclass
from math import ceil, exp

import numpy as np

from biped_model.dynamics import BipedModel
from biped_model.kinematics import standing_configuration
from biped_model.params import LEGS, RobotParams

from biped_impedance_controller.zmp import preview_control_com

#: largest plan (samples of the base trajectory): ~100 s of planning and ~0.4 GB of arrays here;
#: the longest walk (10000 steps) at the default 5 ms has 1.8e6
MAX_PLAN_SAMPLES = 2_000_000


@dataclass(frozen=True)
class GaitParams:
    """Walking pattern parameters (SI units)."""

    hip_height_m: float = 0.58            #: nominal hip-axis height above the stance ground
    stand_time_s: float = 0.5             #: standing still before the first lift-off
    first_leg: str = 'left'               #: the leg lifted first (the paper: left)
    first_step_length_m: float = 0.1      #: foot displacement of the first gait
    first_swing_s: float = 0.4            #: swing duration of the first gait
    first_step_height_m: float = 0.025    #: foot lift of the first gait
    step_length_m: float = 0.2            #: foot displacement from the second gait (2x)
    swing_s: float = 0.8                  #: swing duration from the second gait (2x)
    step_height_m: float = 0.05           #: foot lift from the second gait (2x)
    weight_acceptance_s: float = 0.1      #: weight acceptance after each strike
    n_steps: int = 12                     #: number of steps, then stand
    touchdown_speed_m_s: float = 0.25     #: vertical foot speed of the reference at touchdown
    max_reach_below_m: float = 0.04       #: how far below the expected ground the swing keeps on
    horizontal_start_fraction: float = 0.1  #: ... and starts here, once the foot is up
    horizontal_fraction: float = 0.8      #: horizontal swing motion ends at this swing fraction
    pad_thickness_m: float = 0.01         #: t_pad, known to the controller (pads are hardware)
    stance_compression_m: float = 0.002   #: expected static pad compression under load
    plan_dt_s: float = 0.005              #: sample period of the precomputed base trajectory

    def __post_init__(self) -> None:
        if self.first_leg not in LEGS:
            raise ValueError(f"GaitParams.first_leg must be 'left' or 'right', got "
                             f'{self.first_leg!r}')
        positive = ('hip_height_m', 'first_swing_s', 'swing_s', 'weight_acceptance_s',
                    'touchdown_speed_m_s', 'plan_dt_s', 'pad_thickness_m')
        for name in positive:
            value = getattr(self, name)
            if not (0.0 < value < 1e3):
                raise ValueError(f'GaitParams.{name} must be positive and finite, got {value!r}')
        for name in ('stand_time_s', 'first_step_length_m', 'first_step_height_m',
                     'step_length_m', 'step_height_m', 'max_reach_below_m',
                     'stance_compression_m'):
            value = getattr(self, name)
            if not (0.0 <= value < 1e3):
                raise ValueError(f'GaitParams.{name} must be >= 0 and finite, got {value!r}')
        if not (0.1 <= self.horizontal_fraction <= 1.0):
            raise ValueError('GaitParams.horizontal_fraction must be in [0.1, 1], got '
                             f'{self.horizontal_fraction!r}')
        if not (0.0 <= self.horizontal_start_fraction < self.horizontal_fraction):
            raise ValueError('GaitParams.horizontal_start_fraction must be in [0, '
                             f'horizontal_fraction), got {self.horizontal_start_fraction!r}')
        if not (0 <= self.n_steps <= 10000):
            raise ValueError(f'GaitParams.n_steps must be in [0, 10000], got {self.n_steps!r}')
        if not self.duration_s / self.plan_dt_s < MAX_PLAN_SAMPLES:   # (inf for a tiny dt)
            raise ValueError(f'GaitParams.plan_dt_s = {self.plan_dt_s!r} s samples the '
                             f'{self.duration_s:.6g} s walk '
                             f'{self.duration_s / self.plan_dt_s:.6g} times, more than '
                             f'{MAX_PLAN_SAMPLES}: sample it coarser or plan fewer steps')

    @property
    def duration_s(self) -> float:
        """Time the plan covers: standing, every step and its weight acceptance, 1 s more [s]."""
        t = self.stand_time_s
        if self.n_steps:
            t += self.first_swing_s + self.weight_acceptance_s
            t += (self.n_steps - 1) * (self.swing_s + self.weight_acceptance_s)
        return t + 1.0

    @property
    def plan_samples(self) -> int:
        """Samples of the precomputed base trajectory (``duration_s / plan_dt_s``, rounded up)."""
        return int(ceil(self.duration_s / self.plan_dt_s)) + 1


@dataclass(frozen=True)
class Step:
    """One planned step: ``leg`` swings from ``x_from`` to ``x_to`` (sole centre x) [m, s]."""

    index: int
    leg: str
    lift_time: float
    land_time: float
    x_from: float
    x_to: float
    height: float


def other_leg(leg: str) -> str:
    """The leg that is not ``leg``."""
    return 'right' if leg == 'left' else 'left'


def foot_placements(params: GaitParams) -> list[tuple[str, float, float]]:
    """``(leg, x_from, x_to)`` of each planned step, sole centre x [m]: both feet start at 0,
    the first gait moves ``first_step_length_m``, every later one ``step_length_m``."""
    foot_x = {'left': 0.0, 'right': 0.0}
    leg = params.first_leg
    out = []
    for i in range(params.n_steps):
        length = params.first_step_length_m if i == 0 else params.step_length_m
        out.append((leg, foot_x[leg], foot_x[leg] + length))
        foot_x[leg] += length
        leg = other_leg(leg)
    return out


def quintic(p0: float, v0: float, a0: float, p1: float, v1: float, a1: float,
            duration: float) -> tuple[float, ...]:
    """Coefficients c0..c5 of the quintic meeting position/velocity/acceleration at both ends."""
    t = duration
    c0, c1, c2 = p0, v0, 0.5 * a0
    t2, t3 = t * t, t * t * t
    # Solve the 3x3 system for c3, c4, c5 in closed form.
    d0 = p1 - (c0 + c1 * t + c2 * t2)
    d1 = v1 - (c1 + 2.0 * c2 * t)
    d2 = a1 - 2.0 * c2
    c3 = (10.0 * d0 - 4.0 * d1 * t + 0.5 * d2 * t2) / t3
    c4 = (-15.0 * d0 + 7.0 * d1 * t - d2 * t2) / (t3 * t)
    c5 = (6.0 * d0 - 3.0 * d1 * t + 0.5 * d2 * t2) / (t3 * t2)
    return c0, c1, c2, c3, c4, c5


def eval_quintic(c: tuple[float, ...], t: float) -> tuple[float, float, float]:
    """Position, velocity and acceleration of a quintic at time ``t``."""
    c0, c1, c2, c3, c4, c5 = c
    pos = c0 + t * (c1 + t * (c2 + t * (c3 + t * (c4 + t * c5))))
    vel = c1 + t * (2 * c2 + t * (3 * c3 + t * (4 * c4 + t * 5 * c5)))
    acc = 2 * c2 + t * (6 * c3 + t * (12 * c4 + t * 20 * c5))
    return pos, vel, acc


def swing_reference(params: GaitParams, t: float, t_lift: float, t_land: float,
                    start: tuple[float, float], x_target: float, z_touch: float,
                    height: float) -> tuple[tuple[float, float, float], ...]:
    """Sole-centre reference ``(x, z, pitch)`` of a swinging foot: position, velocity, accel.

    Returns three tuples of 3 float (plain floats: evaluated every control tick).

    The foot first rises (for ``horizontal_start_fraction`` of the swing, so a toe next to a
    higher ground edge clears it), moves horizontally to ``x_target`` until
    ``horizontal_fraction`` of the swing, rises ``height`` above the higher of start and
    touchdown, and comes down to
    ``z_touch`` (the sole height at which the pad meets the expected ground) at ``t_land`` with
    the vertical speed ``touchdown_speed_m_s``, so that the strike is a real impact. Past
    ``t_land`` it keeps descending at that speed, down to ``max_reach_below_m`` under the
    expected ground, so a lower ground is still reached.
    """
    x0, z0 = start
    duration = max(t_land - t_lift, 1e-3)
    tau = t - t_lift
    if tau <= 0.0:
        return (x0, z0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    t_0 = params.horizontal_start_fraction * duration
    t_h = params.horizontal_fraction * duration
    if tau <= t_0:
        x, vx, ax = x0, 0.0, 0.0
    elif tau < t_h:
        x, vx, ax = eval_quintic(quintic(x0, 0, 0, x_target, 0, 0, t_h - t_0), tau - t_0)
    else:
        x, vx, ax = x_target, 0.0, 0.0
    apex = max(z0, z_touch) + height
    half = 0.5 * duration
    v_td = params.touchdown_speed_m_s
    if tau < half:
        z, vz, az = eval_quintic(quintic(z0, 0, 0, apex, 0, 0, half), tau)
    elif tau < duration:
        z, vz, az = eval_quintic(quintic(apex, 0, 0, z_touch, -v_td, 0, half), tau - half)
    else:
        floor = z_touch - params.max_reach_below_m
        z, vz, az = z_touch - v_td * (tau - duration), -v_td, 0.0
        if z <= floor:
            z, vz = floor, 0.0
    return (x, z, 0.0), (vx, vz, 0.0), (ax, az, 0.0)


def settle_reference(params: GaitParams, t: float, t_strike: float,
                     z_strike: float) -> tuple[float, float, float]:
    """Unmodulated post-strike vertical reference: come to rest ``stance_compression_m`` below.

    Used by the computed-torque baseline and the no-modulation ablation, which keep a position
    reference through the impact (first-order approach, 10 ms time constant).
    """
    time_constant = 0.01
    dt = max(t - t_strike, 0.0)
    decay = exp(-dt / time_constant)
    depth = params.stance_compression_m
    return (z_strike - depth * (1.0 - decay), -depth / time_constant * decay,
            depth / time_constant ** 2 * decay)


class GaitPlan:
    """The nominal walk: footsteps and a precomputed base trajectory.

    Parameters
    ----------
    params : GaitParams
    model : BipedModel
        Used for the centre-of-mass height and the centre-of-mass-to-hip offset.
    """

    def __init__(self, params: GaitParams, model: BipedModel) -> None:
        self.params = params
        self.model = model
        self.steps: list[Step] = []
        foot_x = {'left': 0.0, 'right': 0.0}
        t = params.stand_time_s
        for i, (leg, x_from, x_to) in enumerate(foot_placements(params)):
            first = i == 0
            swing = params.first_swing_s if first else params.swing_s
            height = params.first_step_height_m if first else params.step_height_m
            self.steps.append(Step(i, leg, t, t + swing, x_from, x_to, height))
            foot_x[leg] = x_to
            t += swing + params.weight_acceptance_s
        self.final_foot_x = dict(foot_x)
        self.end_time = t + 1.0
        # for nominal_feet: the steps' lift-off times, and both feet after the first i steps
        self._lift_times = [s.lift_time for s in self.steps]
        self._feet_after: list[tuple[float, float]] = [(0.0, 0.0)]
        for s in self.steps:
            left, right = self._feet_after[-1]
            self._feet_after.append((s.x_to, right) if s.leg == 'left' else (left, s.x_to))
        self._zmp_knots = self.zmp_knots()
        self._build_base_trajectory()

    # -------------------------------------------------------------- nominal foot placement
    def nominal_feet(self, t: float) -> tuple[dict[str, float], str | None]:
        """Nominal sole-centre x of each foot at ``t`` and the swinging leg (or None).

        The step under way is found by bisection on the lift-off times (steps follow one
        another: each lands before the next lifts), so planning a walk of N steps, which asks
        this at every plan sample, costs O(N log N), not O(N^2).
        """
        j = bisect_right(self._lift_times, t)      # steps lifted by t
        if j and t < self.steps[j - 1].land_time:  # the last of them still swinging
            step = self.steps[j - 1]
            left, right = self._feet_after[j - 1]
            feet = {'left': left, 'right': right}
            frac = (t - step.lift_time) / (step.land_time - step.lift_time)
            h0, h1 = self.params.horizontal_start_fraction, self.params.horizontal_fraction
            frac = min(1.0, max(0.0, (frac - h0) / (h1 - h0)))
            s = frac * frac * frac * (10 - 15 * frac + 6 * frac * frac)
            feet[step.leg] = step.x_from + s * (step.x_to - step.x_from)
            return feet, step.leg
        left, right = self._feet_after[j]
        return {'left': left, 'right': right}, None

    def zmp_knots(self) -> tuple[np.ndarray, np.ndarray]:
        """Piecewise-linear ZMP reference: (times [s], x [m]).

        Single support: the stance sole centre. The weight-acceptance window before each lift-off
        moves it from where it was onto the sole that will carry the robot; after the last step
        it returns to the middle of the feet.
        """
        p = self.params
        feet0, _ = self.nominal_feet(0.0)
        x = 0.5 * (feet0['left'] + feet0['right'])
        ts, xs = [0.0], [x]
        for step in self.steps:
            stance_x = self.nominal_feet(step.lift_time)[0][other_leg(step.leg)]
            ts += [max(step.lift_time - p.weight_acceptance_s, ts[-1]), step.lift_time,
                   step.land_time]
            xs += [x, stance_x, stance_x]
            x = stance_x
        final = self.final_foot_x
        mid = 0.5 * (final['left'] + final['right'])
        t_last = ts[-1]
        ts += [t_last + p.weight_acceptance_s, self.end_time + 10.0]
        xs += [mid, mid]
        return np.array(ts), np.array(xs)

    def zmp_reference(self, t: float) -> float:
        """ZMP reference x [m] at ``t`` (see :meth:`zmp_knots`)."""
        ts, xs = self._zmp_knots
        return float(np.interp(t, ts, xs))

    def _build_base_trajectory(self) -> None:
        p = self.params
        dt = p.plan_dt_s
        times = np.arange(0.0, self.end_time + dt, dt)
        zmp = np.array([self.zmp_reference(t) for t in times])
        q_stand = standing_configuration(
            self.model.params, p.hip_height_m, (0.0, 0.0),
            (p.pad_thickness_m - p.stance_compression_m,) * 2)
        com_height = float(self.model.center_of_mass(q_stand)[1])
        com_x, _, _, zmp_out = preview_control_com(
            zmp, dt, com_height, self.model.params.gravity, x0=0.0)
        # Base x such that the whole-body COM (legs at their nominal places) is on com_x.
        base_x = com_x.copy()
        z_sole = p.pad_thickness_m - p.stance_compression_m
        for k, t in enumerate(times):
            feet, swing_leg = self.nominal_feet(t)
            for _ in range(2):
                try:
                    q = standing_configuration(
                        self.model.params, p.hip_height_m, (feet['left'], feet['right']),
                        (z_sole, z_sole), base_x=base_x[k])
                except ValueError:
                    break
                offset = float(self.model.center_of_mass(q)[0]) - base_x[k]
                base_x[k] = com_x[k] - offset
        self.times = times
        self.com_x = com_x
        self.zmp_ref = zmp
        self.zmp_planned = zmp_out
        self.com_height = com_height
        self.base_x = base_x
        self.base_xd = np.gradient(base_x, dt)
        self.base_xdd = np.gradient(self.base_xd, dt)
        self._ref_x = base_x.tolist()
        self._ref_xd = self.base_xd.tolist()
        self._ref_xdd = self.base_xdd.tolist()

    def base_reference(self, t: float) -> tuple[float, float, float]:
        """Planned hip-axis x: position [m], velocity [m/s], acceleration [m/s^2] at ``t``.

        Linear interpolation on the uniform plan grid (np.interp on the whole array costs
        ~30 us a call; this is a control-tick hot path).
        """
        u = t / self.params.plan_dt_s
        n = len(self._ref_x) - 1
        if u <= 0.0:
            k, f = 0, 0.0
        elif u >= n:
            k, f = n - 1, 1.0
        else:
            k = int(u)
            f = u - k
        out = []
        for arr in (self._ref_x, self._ref_xd, self._ref_xdd):
            a = arr[k]
            out.append(a + f * (arr[k + 1] - a))
        return out[0], out[1], out[2]


#: plans kept by :func:`gait_plan` (a sweep's worker meets a handful of gait parameter sets)
PLAN_CACHE_SIZE = 8


def gait_plan(params: GaitParams, model: BipedModel) -> GaitPlan:
    """The :class:`GaitPlan` of ``params`` for ``model``'s robot, planned once per process.

    Planning (ZMP preview over the whole walk) takes ~0.1-0.3 s for a short walk and seconds
    for a long one, and every controller, analysis and sweep cell of the same gait and robot
    would plan the same walk again. A plan is never changed after it is made (its arrays are
    read-only), so one can serve them all; the :data:`PLAN_CACHE_SIZE` most recent are kept.
    """
    return _planned(params, model.params)


@functools.lru_cache(maxsize=PLAN_CACHE_SIZE)
def _planned(params: GaitParams, robot: RobotParams) -> GaitPlan:
    plan = GaitPlan(params, BipedModel(robot))
    for value in vars(plan).values():
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
    return plan
