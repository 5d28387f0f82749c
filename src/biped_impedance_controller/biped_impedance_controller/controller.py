"""The walking controller (pure): gait events, impedance modulation, and the three control modes.

One :meth:`WalkingController.update` per control tick maps the measured state (joint and base
state, pad wrenches, gait phases from the detector) to six joint torques.

Leg roles. The *stance* leg is impedance-controlled w.r.t. the base link (Eqs. 16-20); the other
leg is impedance-controlled at its foot (Eqs. 11-13): swinging to the next foothold, or, after the
strike, accepting the weight. While the robot stands before the first step, the first stance leg
is the one lifted second and the other foot holds its place carrying half the weight.

Modulation (Section 3.4), mode ``impedance``: at the strike the foot damping becomes
``modulation_damping_ratio`` (50) times critical, the vertical reference is forced to the contact
height with zero velocity (the paper's ``z_c - t_pad`` for the pad bottom, i.e. the sole height at
the strike for the sole), and the reference force ``f_0`` brings the target weight ``w_t`` onto the
foot, ramping from 0 to ``target_weight_fraction`` of the robot weight over the weight acceptance.
Which impedance the foot takes at the strike is ``modulation``: ``weight_acceptance`` (default)
switches to the weight-acceptance mass and stiffness (``wa_mass``, ``wa_natural_frequency``) at
that damping ratio; ``paper_literal`` keeps the swing's mass and stiffness and changes only the
damping ratio, as Section 3.4 states. Mode ``impedance_no_modulation`` keeps the swing impedance
and a position reference that settles ``stance_compression_m`` below the strike height. Mode
``computed_torque`` (the paper's baseline) tracks joint trajectories from inverse kinematics of the
same references with inverse dynamics along the references plus a joint PD, in every phase, with
nominal (planned) contact forces.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from math import exp, isfinite, pi
from typing import Sequence

import numpy as np
from numpy.linalg import LinAlgError

from biped_model.dynamics import BipedModel, DynamicsTerms, FloatTerms
from biped_model.kinematics import UnreachableError, leg_inverse_kinematics
from biped_model.params import LEGS, leg_joint_indices

from biped_impedance_controller.gait import (
    GaitParams, GaitPlan, gait_plan, other_leg, settle_reference, swing_reference,
)
from biped_impedance_controller.impedance import (
    base_impedance_acceleration, critically_damped, impedance_acceleration,
)
from biped_impedance_controller.whole_body import (
    free_leg_torque, leg_acceleration_for_foot, sole_to_world_wrench, solve3, stance_leg_torque,
)

MODES = ('impedance', 'impedance_no_modulation', 'computed_torque')
#: the impedance of a weight-accepting foot in mode ``impedance`` (module docstring)
MODULATIONS = ('weight_acceptance', 'paper_literal')
_ZERO3 = (0.0, 0.0, 0.0)
#: leg roles
STANCE, SWING, WEIGHT_ACCEPTANCE, HOLD = 'stance', 'swing', 'weight_acceptance', 'hold'


@dataclass(frozen=True)
class ControllerParams:
    """Control-law parameters (SI units)."""

    mode: str = 'impedance'
    #: mode impedance, at the strike: weight_acceptance = wa_mass, wa_natural_frequency and
    #: modulation_damping_ratio; paper_literal = the swing's M and K, only the damping changes
    modulation: str = 'weight_acceptance'
    control_period_s: float = 0.001
    swing_mass: tuple[float, float, float] = (1.0, 1.0, 0.02)          # kg, kg, kg m^2
    swing_natural_frequency: tuple[float, float, float] = (25.0, 25.0, 25.0)  # rad/s
    swing_damping_ratio: float = 1.0
    modulation_damping_ratio: float = 50.0
    #: impedance of the weight-accepting foot (mass, natural frequency): with the damping at 50x
    #: critical, B = 100 sqrt(M K); B / k_pad sets how fast the pad takes the target weight
    wa_mass: tuple[float, float, float] = (0.2, 0.2, 0.01)
    wa_natural_frequency: tuple[float, float, float] = (25.0, 25.0, 25.0)
    target_weight_fraction: float = 0.85
    base_mass: tuple[float, float, float] = (16.0, 16.0, 1.0)          # kg, kg, kg m^2
    base_natural_frequency: tuple[float, float, float] = (8.0, 10.0, 10.0)
    base_damping_ratio: float = 1.0
    #: joint-space PD bandwidth of the computed-torque baseline (hip, knee, ankle) [rad/s]; the
    #: gains are scaled by each leg's effective inertia, and the foot's is tiny: the ankle needs
    #: more
    ct_natural_frequency: tuple[float, float, float] = (50.0, 50.0, 400.0)
    #: the same for the swinging / weight-accepting leg: a stiff position servo (the baseline's
    #: point: it tracks the foot trajectory through the impact)
    ct_swing_natural_frequency: tuple[float, float, float] = (100.0, 100.0, 400.0)
    ct_damping_ratio: float = 1.0
    torque_limit: float = 300.0           #: N m, commanded torques are clipped to this
    fall_height_m: float = 0.35           #: hip below this: fallen
    fall_pitch_rad: float = 0.7
    strike_timeout_s: float = 0.3         #: assume the strike this long after the planned land
    min_weight_acceptance_s: float = 0.05  #: shortest weight acceptance after a late strike
    #: contacts earlier than this fraction of the planned swing are the lifting foot touching
    #: down again (or scuffing), not a strike: the swing goes on
    min_swing_fraction: float = 0.3
    force_filter_hz: float = 20.0         #: first-order low-pass of the measured pad wrenches
    cop_margin_m: float = 0.01            #: stance ankle keeps the CoP this far inside the sole
    #: model mismatch: the controller's model has a base mass this much off the real one [%]
    #: (the simulator's model is never changed; the base inertia follows the mass)
    model_base_mass_error_pct: float = 0.0

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"ControllerParams.mode must be one of {', '.join(MODES)}, "
                             f'got {self.mode!r}')
        if self.modulation not in MODULATIONS:
            raise ValueError('ControllerParams.modulation must be one of '
                             f"{', '.join(MODULATIONS)}, got {self.modulation!r}")
        if not (-90.0 <= self.model_base_mass_error_pct <= 1000.0):
            raise ValueError('ControllerParams.model_base_mass_error_pct must be in [-90, 1000], '
                             f'got {self.model_base_mass_error_pct!r}')
        for name in ('control_period_s', 'swing_damping_ratio', 'modulation_damping_ratio',
                     'base_damping_ratio', 'ct_damping_ratio',
                     'torque_limit', 'fall_height_m', 'fall_pitch_rad', 'strike_timeout_s',
                     'force_filter_hz', 'cop_margin_m', 'min_weight_acceptance_s'):
            value = getattr(self, name)
            if not (0.0 < value < 1e9):
                raise ValueError(f'ControllerParams.{name} must be positive and finite, '
                                 f'got {value!r}')
        if not (0.0 <= self.min_swing_fraction <= 1.0):   # 0: every contact is a strike
            raise ValueError('ControllerParams.min_swing_fraction must be in [0, 1], got '
                             f'{self.min_swing_fraction!r}')
        if not (0.0 <= self.target_weight_fraction <= 1.0):
            raise ValueError('ControllerParams.target_weight_fraction must be in [0, 1], got '
                             f'{self.target_weight_fraction!r}')
        for name in ('swing_mass', 'swing_natural_frequency', 'wa_mass', 'wa_natural_frequency',
                     'ct_natural_frequency', 'ct_swing_natural_frequency', 'base_mass',
                     'base_natural_frequency'):
            values = getattr(self, name)
            if len(values) != 3 or not all(0.0 < float(v) < 1e9 for v in values):
                raise ValueError(f'ControllerParams.{name} needs 3 positive finite values, '
                                 f'got {values!r}')


@dataclass
class ControllerInput:
    """Measurements of one control tick.

    Attributes
    ----------
    t : float
        Simulation time of the state [s].
    q, v : ndarray, shape (9,)
        Generalized positions and velocities (base from odometry, joints from JointState).
    sole_wrench : dict[str, ndarray (3,)]
        Pad wrench (f_x, f_z, m_y) on each foot in its sole frame [N, N, N m].
    phase : dict[str, str]
        Gait phase of each leg from the detector ('swing', 'weight_acceptance',
        'single_support').
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    sole_wrench: dict[str, np.ndarray]
    phase: dict[str, str]


@dataclass
class Strike:
    """What the controller remembers of a heel strike."""

    leg: str
    t: float
    pose: np.ndarray            # sole pose at the strike (x_c, z_c, pitch)
    step_index: int


@dataclass
class LegState:
    role: str
    start_pose: np.ndarray = field(default_factory=lambda: np.zeros(3))  # hold / swing start
    start_time: float = 0.0
    strike: Strike | None = None
    step_index: int = -1
    seen_airborne: bool = False  # the detector reported this leg in swing since its lift-off
    wa_duration: float = 0.1     # weight acceptance length for this strike [s]


class WalkingController:
    """Pure controller; create one per run, call :meth:`update` every control period.

    Parameters
    ----------
    params : ControllerParams
    gait : GaitParams
    model : BipedModel
        The controller's own robot model (it never touches the simulator's).
    plan : GaitPlan, optional
        A plan made for this ``gait`` (and ``model``), reused instead of planning again: a
        plan is never changed by a run, and planning a long walk takes seconds.
    """

    def __init__(self, params: ControllerParams | None = None, gait: GaitParams | None = None,
                 model: BipedModel | None = None, plan: GaitPlan | None = None) -> None:
        self.params = params if params is not None else ControllerParams()
        self.gait = gait if gait is not None else GaitParams()
        self.model = controller_model(model if model is not None else BipedModel(),
                                      self.params.model_base_mass_error_pct)
        if plan is not None and plan.params != self.gait:
            raise ValueError('WalkingController: the plan was made for other gait parameters')
        if plan is not None and plan.model.params != self.model.params:
            raise ValueError('WalkingController: the plan was made for another robot model')
        self.plan = plan if plan is not None else gait_plan(self.gait, self.model)
        p = self.params
        self.swing_impedance = critically_damped(p.swing_mass, p.swing_natural_frequency,
                                                 p.swing_damping_ratio)
        if p.modulation == 'paper_literal':   # Section 3.4: only the damping ratio changes
            self.modulated_impedance = critically_damped(
                p.swing_mass, p.swing_natural_frequency, p.modulation_damping_ratio)
        else:
            self.modulated_impedance = critically_damped(p.wa_mass, p.wa_natural_frequency,
                                                         p.modulation_damping_ratio)
        self.base_impedance = critically_damped(p.base_mass, p.base_natural_frequency,
                                                p.base_damping_ratio)
        self.weight = self.model.params.total_mass * self.model.params.gravity
        self.legs: dict[str, LegState] | None = None
        self.next_step = 0
        self.lift_due: float | None = None
        self.ground = {'left': 0.0, 'right': 0.0}
        self.base_z_ref = None  # filtered hip height reference [m]
        self.strikes: list[Strike] = []
        self.fallen = False
        self.last_tau = np.zeros(6)
        self.clipped_ticks = 0
        self.singular_ticks = 0   #: ticks that held the last torque on a singular 3x3 block
        self.filtered_wrench: dict[str, tuple[float, float, float]] | None = None
        self._joint_slots = {leg: [i - 3 for i in leg_joint_indices(leg)] for leg in LEGS}
        self._filter_gain = 1.0 - exp(-2.0 * pi * self.params.force_filter_hz
                                      * self.params.control_period_s)

    # ---------------------------------------------------------------- public
    def update(self, inp: ControllerInput) -> np.ndarray:
        """Joint torques (6,) [N m] for the measurements ``inp`` (hips, knees, ankles L then R)."""
        q, v = _floats(inp.q), _floats(inp.v)
        ct = self.params.mode == 'computed_torque'
        terms = self.model.float_terms(q, v)
        if self.legs is None:
            self._start(inp, terms)
        self._filter_wrenches(inp, terms)
        self._events(inp, terms)
        if self._check_fall(inp):
            tau = [-5.0 * w for w in v[3:]]  # damped joint hold
        else:
            try:
                tau = self._computed_torque(inp, q, v, terms) if ct else \
                    self._impedance(inp, q, v, terms)
            except LinAlgError:
                # a stretched leg: its 3x3 Jacobian block is singular for this one tick
                self.singular_ticks += 1
                tau = self.last_tau.tolist()
        if not isfinite(sum(tau)) and not all(isfinite(x) for x in tau):
            tau = [0.0] * 6
        limit = self.params.torque_limit
        if max(tau) > limit or min(tau) < -limit:
            self.clipped_ticks += 1
            tau = [min(max(x, -limit), limit) for x in tau]
        self.last_tau = np.array(tau, dtype=float)
        return self.last_tau

    def _filter_wrenches(self, inp: ControllerInput, terms: FloatTerms | DynamicsTerms) -> None:
        """World-frame pad wrenches, low-passed.

        Eq. 17 cancels the measured stance force through the model. Unfiltered, that cancels the
        pad's own damping one control period late: the 500 rad/s horizontal pad mode is then
        unstable under the 1 ms zero-order hold (docs/controller.md). The filter hands the fast
        pad dynamics back to the physics and keeps the slow load in the law.
        """
        world = {leg: sole_to_world_wrench(_floats(inp.sole_wrench[leg]),
                                           float(terms.feet[leg].pose[2])) for leg in LEGS}
        if self.filtered_wrench is None:
            self.filtered_wrench = world
            return
        g = self._filter_gain
        for leg in LEGS:
            old, new = self.filtered_wrench[leg], world[leg]
            self.filtered_wrench[leg] = (old[0] + g * (new[0] - old[0]),
                                         old[1] + g * (new[1] - old[1]),
                                         old[2] + g * (new[2] - old[2]))

    @property
    def stance_leg(self) -> str:
        assert self.legs is not None
        return next(leg for leg in LEGS if self.legs[leg].role == STANCE)

    # ---------------------------------------------------------------- events
    def _start(self, inp: ControllerInput, terms: FloatTerms | DynamicsTerms) -> None:
        first = self.gait.first_leg
        stance = other_leg(first)
        self.legs = {
            stance: LegState(STANCE, _pose(terms, stance), inp.t),
            first: LegState(HOLD, _pose(terms, first), inp.t),
        }
        for leg in LEGS:
            self.ground[leg] = (float(terms.feet[leg].pose[1]) - self.gait.pad_thickness_m
                                + self.gait.stance_compression_m)
        self.base_z_ref = self._base_height_target()

    def _base_height_target(self) -> float:
        return self.gait.hip_height_m + 0.5 * (self.ground['left'] + self.ground['right'])

    def _events(self, inp: ControllerInput, terms: FloatTerms | DynamicsTerms) -> None:
        assert self.legs is not None
        t = inp.t
        steps = self.plan.steps
        # Lift-off: the first step at its planned time, later ones after weight acceptance.
        if self.next_step < len(steps):
            step = steps[self.next_step]
            due = step.lift_time if self.next_step == 0 else self.lift_due
            if due is not None and t >= due - 1e-9:
                leg = step.leg
                self.legs[other_leg(leg)] = LegState(STANCE, _pose(terms, other_leg(leg)), t)
                self.legs[leg] = LegState(SWING, _pose(terms, leg), t,
                                          step_index=self.next_step)
                self.next_step += 1
                self.lift_due = None
        # Strike: the detector says weight acceptance, or the planned land is long past.
        for leg in LEGS:
            state = self.legs[leg]
            if state.role != SWING:
                continue
            step = steps[state.step_index]
            if inp.phase.get(leg) == 'swing':
                state.seen_airborne = True
            # A strike is an off->on contact after this lift-off, never a stale phase.
            early = t - state.start_time < self.params.min_swing_fraction * (
                step.land_time - step.lift_time)
            detected = (state.seen_airborne and not early
                        and inp.phase.get(leg) == 'weight_acceptance')
            overdue = t > step.land_time + self.params.strike_timeout_s
            if detected or overdue:
                strike = Strike(leg, t, _pose(terms, leg), state.step_index)
                self.strikes.append(strike)
                self.legs[leg] = LegState(WEIGHT_ACCEPTANCE, strike.pose.copy(), t, strike,
                                          state.step_index)
                self.ground[leg] = float(strike.pose[1]) - self.gait.pad_thickness_m
                # The other leg lifts when the plan says (weight_acceptance_s after the planned
                # strike) so the base trajectory stays in step with the feet; a late strike (lower
                # ground) shortens the weight acceptance down to min_weight_acceptance_s.
                nominal = step.land_time + self.gait.weight_acceptance_s
                self.lift_due = max(nominal, t + self.params.min_weight_acceptance_s)
                self.legs[leg].wa_duration = self.lift_due - t
        # End of the walk: the last weight-accepting foot keeps holding its share.
        if self.next_step >= len(steps) and self.lift_due is not None and t >= self.lift_due:
            for leg in LEGS:
                if self.legs[leg].role == WEIGHT_ACCEPTANCE:
                    self.legs[leg].role = HOLD
            self.lift_due = None

    def _check_fall(self, inp: ControllerInput) -> bool:
        if not self.fallen:
            q = inp.q
            if q[1] - 0.5 * (self.ground['left'] + self.ground['right']) < \
                    self.params.fall_height_m or abs(q[2]) > self.params.fall_pitch_rad:
                self.fallen = True
        return self.fallen

    # ---------------------------------------------------------------- references
    def _base_reference(self, t: float) -> tuple[tuple[float, float, float], ...]:
        """Base-link reference (x, z, pitch): position, velocity, acceleration (3 float each)."""
        x, xd, xdd = self.plan.base_reference(t)
        target = self._base_height_target()
        period = self.params.control_period_s
        tau_f = 0.3  # s: hip height follows the ground estimate smoothly
        zd = (target - self.base_z_ref) / tau_f
        self.base_z_ref += zd * period
        return (x, self.base_z_ref, 0.0), (xd, zd, 0.0), (xdd, 0.0, 0.0)

    def _weight_target(self, leg: str, t: float) -> float:
        """``w_t`` of the reference force f_0 [N]."""
        state = self.legs[leg]
        if state.role == HOLD:
            return 0.5 * self.weight
        if state.role == WEIGHT_ACCEPTANCE:
            ramp = min(1.0, (t - state.start_time) / max(state.wa_duration, 1e-3))
            return ramp * self.params.target_weight_fraction * self.weight
        return 0.0

    def _foot_reference(self, leg: str, t: float,
                        modulated: bool) -> tuple[tuple[float, float, float], ...]:
        """Sole reference (x, z, pitch): position, velocity, acceleration (3 float each)."""
        state = self.legs[leg]
        if state.role == SWING:
            step = self.plan.steps[state.step_index]
            z_touch = self.ground[other_leg(leg)] + self.gait.pad_thickness_m
            return swing_reference(self.gait, t, state.start_time, step.land_time,
                                   (float(state.start_pose[0]), float(state.start_pose[1])),
                                   step.x_to, z_touch, step.height)
        if state.role == WEIGHT_ACCEPTANCE:
            x, z = float(state.strike.pose[0]), float(state.strike.pose[1])
            if modulated:
                return (x, z, 0.0), _ZERO3, _ZERO3
            z, zd, zdd = settle_reference(self.gait, t, state.strike.t, z)
            return (x, z, 0.0), (0.0, zd, 0.0), (0.0, zdd, 0.0)
        return (float(state.start_pose[0]), float(state.start_pose[1]), 0.0), _ZERO3, _ZERO3

    # ---------------------------------------------------------------- impedance modes
    def _impedance(self, inp: ControllerInput, q: list[float], v: list[float],
                   terms: FloatTerms) -> list[float]:
        """Eqs. 9, 12, 13 (free / weight-accepting leg) and 17, 19 (stance leg): 6 torques."""
        period = self.params.control_period_s
        t = inp.t
        stance = self.stance_leg
        free = other_leg(stance)
        wrench = self.filtered_wrench
        # Eq. 19: desired base acceleration
        ref_p, ref_v, ref_a = self._base_reference(t)
        a0 = base_impedance_acceleration(
            self.base_impedance, [q[i] - ref_p[i] for i in range(3)],
            [v[i] - ref_v[i] for i in range(3)], ref_a, period)
        # Eq. 12: desired foot acceleration of the free / weight-accepting leg
        modulated = self.params.mode == 'impedance'
        role = self.legs[free].role
        imp = self.swing_impedance
        if modulated and role == WEIGHT_ACCEPTANCE:
            imp = self.modulated_impedance
        foot = terms.feet[free]
        f_free = wrench[free]
        if role == SWING:
            # A swinging foot has no force to comply with. The only force it meets is the last
            # of its load at lift-off: yielding to it would fling the foot up and the stiffness
            # would tap it back down (lift-off chatter). Treated as a disturbance instead.
            f_free = _ZERO3
        fp, fv, fa = self._foot_reference(free, t, modulated)
        w_t = self._weight_target(free, t)  # f_0 = (0, w_t, 0)
        xdd = impedance_acceleration(
            imp, [foot.pose[i] - fp[i] for i in range(3)],
            [foot.velocity[i] - fv[i] for i in range(3)],
            (f_free[0], f_free[1] - w_t, f_free[2]), fa, period)
        qdd_u = leg_acceleration_for_foot(terms, free, xdd, a0)
        tau_u = free_leg_torque(terms, free, qdd_u, a0, f_free)
        tau_c = stance_leg_torque(terms, stance, a0, wrench[stance], free, qdd_u, f_free)
        tau = [0.0] * 6
        for slot, value in zip(self._joint_slots[free], tau_u):
            tau[slot] = value
        for slot, value in zip(self._joint_slots[stance], tau_c):
            tau[slot] = value
        ankle = self._joint_slots[stance][2]
        tau[ankle] = self._cop_limited_ankle(tau[ankle], wrench[stance])
        return tau

    def _cop_limited_ankle(self, tau_ankle: float, wrench: Sequence[float]) -> float:
        """Clip a stance ankle torque so that the centre of pressure stays on the sole.

        A foot resting on its pads balances the ankle torque with the pad moment about the ankle,
        ``|tau_a| ~ |f_z x_cop + f_x h_a|``; asking for more only tips the foot over its heel or
        toe (Eq. 4's m_c cannot exceed what the two vertical springs carry).
        """
        half = 0.5 * self.model.params.foot_length - self.params.cop_margin_m
        fz = max(float(wrench[1]), 0.0)
        limit = fz * max(half, 0.0) + abs(float(wrench[0])) * self.model.params.ankle_height
        return min(max(float(tau_ankle), -limit), limit)

    # ---------------------------------------------------------------- computed torque
    def _desired_joints(self, t: float, base: Sequence[float],
                        stance_pose: Sequence[float]) -> list[float]:
        """Joint references (9 float): inverse kinematics of the planned base and feet.

        The stance foot is taken where it is (measured ``stance_pose``): the joint targets then
        carry the base-pose error, which the joints alone cannot see when the whole robot tips
        on its compliant pads.
        """
        q = [float(base[0]), float(base[1]), float(base[2])] + [0.0] * 6
        for leg in LEGS:
            state = self.legs[leg]
            if state.role == STANCE:
                # the sole should be flat: its tilt on the pads is an error
                pose = (float(stance_pose[0]), float(stance_pose[1]), 0.0)
            else:
                ref = self._foot_reference(leg, t, modulated=False)[0]
                pose = (ref[0], ref[1], 0.0)
            i, j, k = leg_joint_indices(leg)
            q[i], q[j], q[k] = leg_inverse_kinematics(self.model.params, tuple(q[:3]), pose)
        return q

    def _computed_torque(self, inp: ControllerInput, q: list[float], v: list[float],
                         terms: FloatTerms) -> list[float]:
        """The paper's baseline: joint-space computed torque (Eqs. 5-7 inverted) + joint PD."""
        p = self.params
        t = inp.t
        delta = p.control_period_s
        ref_p, ref_v, ref_a = self._base_reference(t)
        stance = self.stance_leg
        free = other_leg(stance)
        try:
            stance_pose = terms.feet[stance].pose
            q_d = self._desired_joints(t, ref_p, stance_pose)
            q_p = self._desired_joints(t + delta, [ref_p[i] + delta * ref_v[i] for i in range(3)],
                                       stance_pose)
            q_m = self._desired_joints(t - delta, [ref_p[i] - delta * ref_v[i] for i in range(3)],
                                       stance_pose)
        except UnreachableError:
            return self.last_tau.tolist()
        # central differences of the joint references; the base's are planned
        qd_d = list(ref_v) + [(a - b) / (2 * delta) for a, b in zip(q_p[3:], q_m[3:])]
        qdd_star = list(ref_a) + [(a - 2 * b + c) / (delta * delta)
                                  for a, b, c in zip(q_p[3:], q_d[3:], q_m[3:])]
        # Feed-forward: floating-base inverse dynamics along the planned joint accelerations, with
        # the stance sole as the root (the base acceleration keeps it still). Feedback: joint PD
        # per leg (Eqs. 5-6), scaled by the leg's effective inertia Lambda = ((M^-1)_leg)^-1,
        # the inertia its joint torques meet on the floating robot: a torque at the hip also
        # turns the base, so Lambda_hip (~0.04 kg m^2) is 13x below the locked-base M_hip,hip.
        # Gains scaled by M_leg,leg put 2 zeta w_n T M / Lambda > 2 at 1 kHz: the torques then
        # reversed every tick at the 300 N m limit. Putting the PD inside the root-based inverse
        # dynamics reflects the whole robot's inertia onto the light foot on its pad: unstable
        # too.
        m, h = terms.mass_matrix, terms.bias
        c = leg_joint_indices(stance)
        jc, ju = terms.feet[stance].jacobian, terms.feet[free].jacobian
        ba = terms.feet[stance].bias_acceleration
        base = solve3([jc[r][:3] for r in range(3)],
                      [sum(jc[r][n] * qdd_star[n] for n in c) + ba[r] for r in range(3)])
        qdd_star[:3] = [-base[0], -base[1], -base[2]]
        gen = _mass_times(m, qdd_star, h)
        # The other foot's contact force is the planned one (no force measurement); the stance
        # force follows from the base rows.
        f_free = 0.0 if self.legs[free].role == SWING else self._weight_target(free, t)
        gen = [g - ju[1][i] * f_free for i, g in enumerate(gen)]
        f_stance = solve3([(jc[0][i], jc[1][i], jc[2][i]) for i in range(3)], gen[:3])
        gen = [g - (jc[0][i] * f_stance[0] + jc[1][i] * f_stance[1] + jc[2][i] * f_stance[2])
               for i, g in enumerate(gen)]
        tau = gen[3:]
        m_inv = np.linalg.inv(np.array(m))
        zeta2 = 2.0 * p.ct_damping_ratio
        for leg in LEGS:
            w = (p.ct_natural_frequency if self.legs[leg].role == STANCE
                 else p.ct_swing_natural_frequency)
            i, _, k = idx = leg_joint_indices(leg)
            pd = [wn * wn * (q_d[n] - q[n]) + zeta2 * wn * (qd_d[n] - v[n])
                  for wn, n in zip(w, idx)]
            for n, extra in zip(idx, np.linalg.solve(m_inv[i:k + 1, i:k + 1], pd).tolist()):
                tau[n - 3] += extra
        return tau


def controller_model(model: BipedModel, base_mass_error_pct: float) -> BipedModel:
    """The controller's model: ``model`` itself, or a copy whose base mass is off by
    ``base_mass_error_pct`` percent (its inertia, a uniform bar, follows the mass)."""
    if base_mass_error_pct == 0.0:
        return model
    mass = model.params.base_mass * (1.0 + 0.01 * base_mass_error_pct)
    return BipedModel(replace(model.params, base_mass=mass))


def _floats(values: Sequence[float] | np.ndarray) -> list[float]:
    """Plain Python floats of a 1-D array or sequence (arithmetic on them is the fast path)."""
    if isinstance(values, np.ndarray):
        return values.astype(float, copy=False).tolist()
    return [float(x) for x in values]


def _mass_times(m: list[list[float]], a: list[float], h: list[float]) -> list[float]:
    """``M a + h`` (9 float), skipping the blocks that are zero between the two legs."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    out = []
    for i, mi in enumerate(m):
        base = mi[0] * a0 + mi[1] * a1 + mi[2] * a2 + h[i]
        left = mi[3] * a3 + mi[4] * a4 + mi[5] * a5
        right = mi[6] * a6 + mi[7] * a7 + mi[8] * a8
        out.append(base + (left + right if i < 3 else left if i < 6 else right))
    return out


def _pose(terms: FloatTerms | DynamicsTerms, leg: str) -> np.ndarray:
    """A copy (3,) of the sole pose of ``leg`` (remembered at events; not a per-tick path)."""
    return np.array(terms.feet[leg].pose, dtype=float)
