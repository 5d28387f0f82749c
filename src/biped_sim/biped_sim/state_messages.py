"""What the simulator publishes of state k, without ROS: topic, message kind and its fields.

One list for both message paths of the node: the arguments of ``fastcdr.encode_<kind>`` (CDR
bytes, ``fast_cdr: true``) are those of ``biped_common.messages_ros.<kind>`` (rclpy objects).
``/foot_contacts`` comes first: the gait-phase node computes the phase while the rest goes out,
and the controller waits for that phase last. ``/clock`` is not here: it goes out after these,
and only when :class:`biped_sim.clock_rate.ClockSchedule` says so.
"""

from __future__ import annotations

from typing import Any

from biped_common import topics
from biped_common.conversions import pitch_to_quaternion, world_to_base_velocity
from biped_model.params import JOINT_NAMES
from biped_sim.simulator import ContactReading, Simulator

#: the keys of :func:`state_messages`, in publication order, with their topics
STATE_TOPICS = {'contacts': topics.FOOT_CONTACTS, 'joints': topics.JOINT_STATES,
                'left': topics.FOOT_WRENCH['left'], 'right': topics.FOOT_WRENCH['right'],
                'odom': topics.GROUND_TRUTH_ODOM}


def state_messages(sim: Simulator, ns: int, reading: ContactReading | None = None
                   ) -> list[tuple[str, str, tuple[Any, ...]]]:
    """``(key of STATE_TOPICS, kind, arguments)`` of the state of ``sim`` stamped ``ns`` [ns].

    ``reading``: what the foot sensors report (:class:`biped_sim.sensors.ForceSensor`; default
    the simulator's exact reading).

    Joint states carry q, qdot and the applied torque of the six joints; the wrenches the planar
    sole wrench (fx, 0, fz), (0, my, 0) in ``l_sole`` / ``r_sole``; odometry the base pose as a
    pitch quaternion and its twist in ``base_link`` (as ``conversions.fill_odom``).
    """
    q, v = sim.q, sim.v
    reading = sim.contact_reading() if reading is None else reading
    out: list[tuple[str, str, tuple[Any, ...]]] = [
        ('contacts', 'joint_state', (ns, topics.CONTACT_POINT_NAMES,
                                     reading.compression.tolist(),
                                     reading.compression_rate.tolist(),
                                     reading.vertical_force.tolist())),
        ('joints', 'joint_state', (ns, JOINT_NAMES, q[3:].tolist(), v[3:].tolist(),
                                   sim.applied_torque.tolist()))]
    for leg in ('left', 'right'):
        fx, fz, my = reading.wrench[leg].tolist()
        out.append((leg, 'wrench_stamped', (ns, topics.SOLE_FRAME[leg], (fx, 0.0, fz),
                                            (0.0, my, 0.0))))
    x, z, theta = (float(a) for a in q[:3])
    vx, vz, w = (float(a) for a in v[:3])
    vx_b, vz_b = world_to_base_velocity(theta, vx, vz)
    out.append(('odom', 'odometry', (ns, topics.ODOM_FRAME, topics.BASE_FRAME, (x, 0.0, z),
                                     pitch_to_quaternion(theta), (vx_b, 0.0, vz_b),
                                     (0.0, w, 0.0))))
    return out
