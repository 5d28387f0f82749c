"""The planar biped on the paper's pads: fixed-step simulator (pure Python, no ROS).

State: generalized coordinates ``q`` and velocities ``v`` (9,) of :mod:`biped_model.params` plus
the horizontal pad anchors ``x_org`` of each foot. Each physics step of ``dt`` evaluates the pad
forces (Eqs. 1-3, :mod:`biped_sim.contact`) on the ground profile and the stops of any joint
beyond its limit (:mod:`biped_sim.joint_limits`), then advances with the symplectic Euler step
that is implicit in the pad damping (:mod:`biped_sim.integrator`). The joint torques are held
over a control period of ``steps_per_control`` steps (zero-order hold).

Example
-------
>>> sim = Simulator()      # standing on flat ground, weight evenly on all four points
>>> sim.advance([0.0] * 6)                 # one control period (1 ms) with zero torques
>>> reading = sim.contact_reading()
"""

from __future__ import annotations

from dataclasses import dataclass
from math import cos, isfinite, sin

import numpy as np

from biped_model.dynamics import BipedModel, TREE_PARENT
from biped_model.kinematics import standing_configuration
from biped_model.params import LEGS, NJ, NQ
from biped_sim.body_contact import BodyContactParams, body_contact_directions
from biped_sim.contact import PadForces, PadParams, evaluate_pads
from biped_sim.ground import GroundProfile
from biped_sim.integrator import TreeSparsity, dot, implicit_velocity
from biped_sim.joint_limits import JointStops, stop_directions


class SimulationDiverged(FloatingPointError):
    """The state became non-finite (NaN or inf)."""


@dataclass(frozen=True)
class SimParams:
    """Integrator settings.

    Attributes
    ----------
    dt : float
        Physics step [s]. 0.5 ms is the measured trade-off: a 2 s drop-and-stand run agrees
        with one at 0.05 ms within the tolerances of ``docs/model.md`` and runs > 10x real
        time (``benchmarks/RESULTS_physics.md``).
    steps_per_control : int
        Physics steps per control period (torques held in between).
    torque_limit : float
        Saturation of every joint torque, ``|tau| <= torque_limit`` [N m].
    gravity : float
        [m/s^2]; overrides ``RobotParams.gravity`` inside the simulator.
    implicit_stiffness : float
        ``theta`` in [0, 1]: 0 keeps the pad springs symplectic (accurate restitution), 1 is
        the linearly implicit Euler step (more numerical damping, see ``docs/model.md``).
    joint_limit_stiffness : float
        Stiffness ``k_s`` of the stops that enforce the URDF's joint limits
        (:mod:`biped_sim.joint_limits`) [N m/rad]; 0 switches them off. 1e4: 30 mrad past the
        limit at the 300 N m torque limit.
    joint_limit_damping : float
        Damping ``d_s`` of the stops [N m s/rad]: damping ratio ~0.5 for the hip and knee, ~3
        for the light ankle, plus the implicit step's own ``k_s dt``.
    body_contact_stiffness, body_contact_damping, body_contact_friction : float
        Ground contact of knees, hip and torso top (:mod:`biped_sim.body_contact`): ``k_b``
        [N/m] (0 switches it off), ``d_b`` [N s/m] and Coulomb ``mu`` [-].
    """

    dt: float = 0.0005
    steps_per_control: int = 2
    torque_limit: float = 300.0
    gravity: float = 9.81
    implicit_stiffness: float = 0.0
    joint_limit_stiffness: float = 1.0e4
    joint_limit_damping: float = 20.0
    body_contact_stiffness: float = 5.0e4
    body_contact_damping: float = 500.0
    body_contact_friction: float = 0.8

    def __post_init__(self) -> None:
        if not (isinstance(self.dt, (int, float)) and isfinite(self.dt) and 0.0 < self.dt <= 0.01):
            raise ValueError(f'SimParams.dt must be in (0, 0.01] s, got {self.dt!r}')
        if isinstance(self.steps_per_control, bool) or not isinstance(
                self.steps_per_control, (int, np.integer)) or self.steps_per_control < 1:
            raise ValueError(
                f'SimParams.steps_per_control must be an integer >= 1, got '
                f'{self.steps_per_control!r}')
        if not (isfinite(self.torque_limit) and self.torque_limit > 0.0):
            raise ValueError(
                f'SimParams.torque_limit must be positive and finite, got {self.torque_limit!r}')
        if not (isfinite(self.gravity) and 0.0 <= self.gravity < 1e3):
            raise ValueError(f'SimParams.gravity must be >= 0 and finite, got {self.gravity!r}')
        if not (0.0 <= self.implicit_stiffness <= 1.0):
            raise ValueError(
                f'SimParams.implicit_stiffness must be in [0, 1], got {self.implicit_stiffness!r}')
        for name in ('joint_limit_stiffness', 'joint_limit_damping', 'body_contact_stiffness',
                     'body_contact_damping', 'body_contact_friction'):
            value = getattr(self, name)
            if not (isfinite(value) and value >= 0.0):
                raise ValueError(f'SimParams.{name} must be >= 0 and finite, got {value!r}')

    @property
    def control_period(self) -> float:
        """``dt * steps_per_control`` [s]."""
        return self.dt * self.steps_per_control

    @classmethod
    def for_control_period(cls, control_period: float, steps_per_control: int,
                           **kwargs) -> 'SimParams':
        """Settings with ``dt = control_period / steps_per_control``."""
        return cls(dt=control_period / steps_per_control, steps_per_control=steps_per_control,
                   **kwargs)


@dataclass
class ContactReading:
    """What the foot sensors see at the current state.

    Attributes
    ----------
    compression : ndarray, (4,)
        ``p_i = t_pad - (z_i - ground(x_i))`` clipped at 0 [m] (l_heel, l_toe, r_heel, r_toe).
    compression_rate : ndarray, (4,)
        ``dp_i/dt`` [m/s], 0 where not in contact.
    vertical_force : ndarray, (4,)
        ``f_v,i >= 0`` (Eqs. 1/2 clamped) [N].
    horizontal_force : ndarray, (2,)
        ``f_h`` of Eq. 3 per foot (left, right), world x [N]; 0 while the foot does not touch.
    in_contact : ndarray of bool, (4,)
        ``p_i > 0``.
    wrench : dict
        leg -> ndarray (3,) ``(f_x, f_z, m_y)``: resultant pad force on the foot in the sole frame
        (x along the sole, z normal to it) and its moment about the sole centre (torque about
        +y, REP 103). ``m_y`` is the exact moment of the applied forces: Eq. 4 plus the lever of
        ``f_h`` at the toe, which vanishes for a flat foot as the paper assumes.
    eq4_moment : ndarray, (2,)
        Eq. 4 exactly (vertical forces only) per foot [N m].
    x_org : tuple
        Horizontal anchors (left, right) [m], None while a foot does not touch.
    """

    compression: np.ndarray
    compression_rate: np.ndarray
    vertical_force: np.ndarray
    horizontal_force: np.ndarray
    in_contact: np.ndarray
    wrench: dict
    eq4_moment: np.ndarray = None
    x_org: tuple = (None, None)

    def foot_load(self, leg: str) -> float:
        """Vertical load of one foot, ``f_v,heel + f_v,toe`` [N] (Eq. 2)."""
        if leg not in LEGS:
            raise ValueError(f"unknown leg '{leg}' (expected 'left' or 'right')")
        i = 2 * LEGS.index(leg)
        return float(self.vertical_force[i] + self.vertical_force[i + 1])


def standing_state(model: BipedModel, pad: PadParams, ground: GroundProfile,
                   hip_height: float = 0.58, foot_x: tuple[float, float] = (0.0, 0.0),
                   base_x: float | None = 0.0, gravity: float | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Upright standing state with every pad point at its static compression.

    The weight ``m g`` is split evenly over the four points, so each is compressed by
    ``m g / (4 k_v)`` (1.96 mm for the paper's robot); the soles are flat. The even split is a
    static equilibrium only with the centre of mass above the middle of the sole centres: pass
    ``base_x=None`` to place the hip axis so (with ``base_x = 0`` and the feet at 0 the centre of
    mass is 17 mm ahead of the soles: the pads then rock the robot onto its toes unless the
    controller shifts the weight back).

    Parameters
    ----------
    hip_height : float
        Hip axis height above z = 0 [m].
    foot_x : (left, right)
        Sole-centre x [m].
    base_x : float or None
        Hip axis x [m]; None: the x that puts the centre of mass above the mean of ``foot_x``.
    gravity : float, optional
        Default ``model.params.gravity``.

    Returns
    -------
    q, v : ndarray (9,), ndarray (9,)
        ``v = 0``.

    Raises
    ------
    ValueError
        If a foot straddles a ground step (heel and toe on different heights) or the pose is
        out of reach.
    """
    p = model.params
    g = p.gravity if gravity is None else gravity
    squeeze = p.total_mass * g / (4.0 * pad.k_v)
    heights = []
    for leg, fx in zip(LEGS, foot_x):
        z_heel = ground.height(fx - 0.5 * p.foot_length)
        z_toe = ground.height(fx + 0.5 * p.foot_length)
        if z_heel != z_toe:
            raise ValueError(f'{leg} foot at x = {fx} straddles a ground step '
                             f'(heel on {z_heel} m, toe on {z_toe} m)')
        heights.append(z_heel + pad.t_pad - squeeze)
    if base_x is not None:
        q = standing_configuration(p, hip_height, tuple(foot_x), tuple(heights), base_x)
        return q, np.zeros(NQ)
    target = 0.5 * (foot_x[0] + foot_x[1])
    x = target
    for _ in range(50):
        q = standing_configuration(p, hip_height, tuple(foot_x), tuple(heights), x)
        error = float(model.center_of_mass(q)[0]) - target
        if abs(error) < 1e-12:
            break
        x -= error
    return q, np.zeros(NQ)


_TREE = TreeSparsity(TREE_PARENT)
#: nonzero Jacobian columns of the x / z row of each pad point (l_heel, l_toe, r_heel, r_toe)
_COLS_X = ((0, 2, 3, 4, 5), (0, 2, 3, 4, 5), (0, 2, 6, 7, 8), (0, 2, 6, 7, 8))
_COLS_Z = ((1, 2, 3, 4, 5), (1, 2, 3, 4, 5), (1, 2, 6, 7, 8), (1, 2, 6, 7, 8))


def _vector(name: str, value, n: int) -> list[float]:
    """``value`` as ``n`` finite floats (ValueError naming ``name`` otherwise).

    Called with every control period's torques: plain floats, 0.6-1.2 against 4.6 µs for the
    numpy conversion and check (a list or an array of 6), and no numpy call in the live loop's
    cold caches.
    """
    out = None
    # a (6, 1) array would convert element by element, and so would the string '123456'
    if not (isinstance(value, np.ndarray) and value.ndim != 1
            or isinstance(value, (str, bytes))):
        try:
            out = [float(x) for x in value]
        except (TypeError, ValueError):   # not iterable, or elements that are not numbers
            pass
    if out is None or len(out) != n:
        try:
            shape = np.shape(value)
        except ValueError:   # ragged
            shape = 'ragged'
        if shape == (n,):
            raise ValueError(f'{name} must be {n} numbers, got {value!r}')
        raise ValueError(f'{name} must have shape ({n},), got {shape}')
    if not all(map(isfinite, out)):
        raise ValueError(f'{name} must be finite, got {out}')
    return out


class Simulator:
    """Fixed-step simulator of the planar biped on compliant pads.

    Parameters
    ----------
    model : BipedModel, optional
    pad : PadParams, optional
    ground : GroundProfile, optional
        Flat by default.
    params : SimParams, optional
    q0, v0 : array_like (9,), optional
        Initial state; default :func:`standing_state` with ``base_x=None`` (centre of mass
        above the feet, so the even load split is an equilibrium), at rest.
    """

    def __init__(self, model: BipedModel | None = None, pad: PadParams | None = None,
                 ground: GroundProfile | None = None, params: SimParams | None = None,
                 q0=None, v0=None) -> None:
        self.model = model if model is not None else BipedModel()
        self.pad = pad if pad is not None else PadParams()
        self.ground = ground if ground is not None else GroundProfile()
        self.params = params if params is not None else SimParams()
        if q0 is None:
            q0, _ = standing_state(self.model, self.pad, self.ground, base_x=None,
                                   gravity=self.params.gravity)
        if v0 is None:
            v0 = np.zeros(NQ)
        self._tau = [0.0] * NJ
        self.stops = JointStops.urdf(self.params.joint_limit_stiffness,
                                     self.params.joint_limit_damping)
        self.body = BodyContactParams(stiffness=self.params.body_contact_stiffness,
                                      damping=self.params.body_contact_damping,
                                      friction=self.params.body_contact_friction)
        rp = self.model.params
        # the body points reach at most this far below the hip axis: above it no body contact
        # is possible, whatever the pose (one comparison per step while walking)
        self._body_reach = max(rp.thigh_length, rp.base_length) + max(
            [0.0] + [z for _, z in self.ground.steps])
        self.reset(q0, v0)

    # ------------------------------------------------------------------ state
    @property
    def t(self) -> float:
        """Simulation time [s] (``t0 + k dt``, no accumulated rounding)."""
        return self._t0 + self._k * self.params.dt

    @property
    def step_count(self) -> int:
        """Physics steps since the last reset."""
        return self._k

    @property
    def q(self) -> np.ndarray:
        """Generalized coordinates (9,) (a copy)."""
        return np.array(self._q)

    @property
    def v(self) -> np.ndarray:
        """Generalized velocities (9,) (a copy)."""
        return np.array(self._v)

    @property
    def applied_torque(self) -> np.ndarray:
        """Joint torques (6,) after saturation, applied in the last step [N m]."""
        return np.array(self._tau)

    @property
    def joint_limit_steps(self) -> int:
        """Physics steps since the last reset that began with a joint beyond its limit."""
        return self._stop_steps

    @property
    def body_contact_steps(self) -> int:
        """Physics steps since the last reset that began with a knee, the hip or the torso
        on the ground (the robot has fallen)."""
        return self._body_steps

    @property
    def x_org(self) -> tuple:
        """Horizontal pad anchors (left, right) [m], None while a foot does not touch."""
        return tuple(self._x_org)

    def reset(self, q, v, t: float = 0.0) -> None:
        """Set the state; the pad anchors are re-established at the next evaluation.

        Raises
        ------
        ValueError
            If ``q`` or ``v`` is not a finite (9,) vector or ``t`` is not finite.
        """
        self._q = _vector('q', q, NQ)
        self._v = _vector('v', v, NQ)
        if not isfinite(t):
            raise ValueError(f't must be finite, got {t!r}')
        self._t0 = float(t)
        self._k = 0
        self._stop_steps = 0
        self._body_steps = 0
        self._x_org = [None, None]
        self._tau = [0.0] * NJ
        self._kernel_cache = None
        self._pads_cache = None

    # ------------------------------------------------------------------ stepping
    def _saturate(self, tau) -> list[float]:
        tau = _vector('tau', tau, NJ)
        lim = self.params.torque_limit
        return [lim if x > lim else (-lim if x < -lim else x) for x in tau]

    def step(self, tau) -> None:
        """One physics step of ``dt`` with joint torques ``tau`` (6,) [N m], saturated.

        Raises
        ------
        ValueError
            If ``tau`` is not a finite (6,) vector.
        SimulationDiverged
            If the state becomes non-finite.
        """
        self._tau = self._saturate(tau)
        self._step()

    def advance(self, tau) -> None:
        """One control period: ``steps_per_control`` steps with ``tau`` held."""
        self._tau = self._saturate(tau)
        for _ in range(self.params.steps_per_control):
            self._step()

    def _step(self) -> None:
        prm = self.params
        dt = prm.dt
        q, v = self._q, self._v
        mm, h, points, _ = self._kernel_at_state()
        pads = self._pads_at(points)
        t0, t1, t2, t3, t4, t5 = self._tau
        force = [-h[0], -h[1], -h[2], t0 - h[3], t1 - h[4], t2 - h[5], t3 - h[6], t4 - h[7],
                 t5 - h[8]]
        # One-sided directions first (pad verticals, joint stops): a step that would make one
        # pull is solved again without it (the clamp of Eq. 1; a stop never pulls either).
        dirs = []
        jvs = []   # their row . v: the points' vertical velocities, the stops' joint rates
        for i in range(4):
            f, stiff, damp = pads.vertical[i]
            if f > 0.0:
                dirs.append((points[i][5], _COLS_Z[i], f, stiff, damp))
                jvs.append(points[i][3])
        if self.stops.enabled and not self.stops.all_inside(q):
            stops, rates = stop_directions(self.stops, q, v, dt)
            if stops:
                self._stop_steps += 1
                dirs += stops
                jvs += rates
        friction = ()
        if self.body.enabled and q[1] < self._body_reach:
            body, rates, friction = body_contact_directions(
                self.body, self.model.params, self.ground.height, q, v)
            if body:
                self._body_steps += 1
                dirs += body
                jvs += rates
        n_sided = len(dirs)
        for leg in (0, 1):
            hz = pads.horizontal[leg]
            if hz is not None:
                dirs.append((points[2 * leg + 1][4], _COLS_X[2 * leg + 1]) + hz)
        dirs += friction
        theta = prm.implicit_stiffness
        for _ in range(5):
            try:
                vp = implicit_velocity(mm, force, v, dt, dirs, _TREE, theta)
            except ValueError as exc:
                # M + dt (D + theta dt S) J^T J is positive definite for every finite state;
                # a failed factorisation means the pad terms have outgrown float64 (a point
                # driven metres into the ground at km/s): the run has diverged.
                raise SimulationDiverged(
                    f'step system not solvable at t = {self.t:.6f} s ({exc}; max |v| = '
                    f'{max(abs(x) for x in v):.3g}); reduce dt or check the torques') from None
            # The linearised damper may pull if the pad extends faster than 1/(1.5 alpha)
            # within the step: release those points (the clamp of Eq. 1) and solve again.
            keep = []
            keep_jv = []
            for d, jv in zip(dirs[:n_sided], jvs):
                jvp = dot(d[1])(d[0], vp)
                if d[2] - theta * dt * d[3] * jvp - d[4] * (jvp - jv) >= 0.0:
                    keep.append(d)
                    keep_jv.append(jv)
            if len(keep) == n_sided:
                break
            dirs = keep + dirs[n_sided:]
            jvs = keep_jv
            n_sided = len(keep)
            mm = self.model.kernel(q, v, prm.gravity)[0]
        qp = [qi + dt * vi for qi, vi in zip(q, vp)]
        if not isfinite(sum(qp) + sum(vp)):
            raise SimulationDiverged(
                f'simulation state became non-finite at t = {self.t:.6f} s '
                f'(q = {qp}, v = {vp}); reduce dt or check the torques')
        self._q, self._v = qp, vp
        self._x_org = pads.x_org
        self._k += 1

    def _kernel_at_state(self):
        """``model.kernel`` at the current state, computed once per state.

        A control tick reads the sensors (:meth:`contact_reading`) at the state the next step
        starts from: both use the same kernel. The state lists are replaced, never mutated, by
        a step or :meth:`reset`, so their identity tells whether the cache is current.
        """
        cache = self._kernel_cache
        if cache is not None and cache[0] is self._q and cache[1] is self._v:
            return cache[2]
        out = self.model.kernel(self._q, self._v, self.params.gravity, with_feet=True)
        self._kernel_cache = (self._q, self._v, out)
        return out

    def _pads_at(self, points) -> PadForces:
        """``evaluate_pads`` (Eqs. 1-3) at the current state, computed once per state.

        Like the kernel: the sensors and the step that follows them read the same pads. The
        pads are a function of the contact points and the toe anchors, and both are replaced,
        never mutated, by a step, so their identity tells whether the cache is current.
        """
        cache = self._pads_cache
        if cache is not None and cache[0] is points and cache[1] is self._x_org:
            return cache[2]
        pads = evaluate_pads(points, self.ground.height, self.pad, self._x_org)
        self._pads_cache = (points, self._x_org, pads)
        return pads

    # ------------------------------------------------------------------ sensing
    def contact_reading(self) -> ContactReading:
        """Pad compressions, forces and per-foot wrenches at the current state."""
        _, _, points, feet = self._kernel_at_state()
        pads = self._pads_at(points)
        fv = [pads.vertical[i][0] for i in range(4)]
        fh = [0.0 if pads.horizontal[k] is None else pads.horizontal[k][0] for k in (0, 1)]
        wrench = {}
        eq4 = []
        for k, leg in enumerate(LEGS):
            xc, zc, phi = feet[k][0], feet[k][1], feet[k][2]
            heel, toe = points[2 * k], points[2 * k + 1]
            rhx, rtx, rtz = heel[0] - xc, toe[0] - xc, toe[1] - zc
            m_c = -(rhx * fv[2 * k] + rtx * fv[2 * k + 1])
            eq4.append(m_c)
            fx, fz = fh[k], fv[2 * k] + fv[2 * k + 1]
            c, s = cos(phi), sin(phi)
            wrench[leg] = np.array([fx * c - fz * s, fx * s + fz * c, m_c + rtz * fx])
        return ContactReading(
            compression=np.array(pads.compression),
            compression_rate=np.array(pads.compression_rate),
            vertical_force=np.array(fv),
            horizontal_force=np.array(fh),
            in_contact=np.array([p > 0.0 for p in pads.compression]),
            wrench=wrench,
            eq4_moment=np.array(eq4),
            x_org=tuple(pads.x_org),
        )
