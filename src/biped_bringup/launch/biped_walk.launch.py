"""Launch the walking system on a ROS 2 Jazzy install (the same processes biped-walk starts).

    ros2 launch biped_bringup biped_walk.launch.py scenario:=flat controller:=impedance \
        duration:=12.0 record:=true [robot_state_publisher:=true] [loop_qos:=reliable]

Parameters: share/biped_bringup/config/<node>.yaml, then config/scenarios/<scenario>.yaml (the
scenario's ground and gait, generated from biped_bringup.scenarios), then the arguments. With
record:=true a `ros2 bag record` of every topic runs beside it (storage mcap, into bag:=, by
default bags/launch_<time>), and the nodes hold their first state, command and phase until it
listens, so the bag starts at t = 0 as biped-walk's do. loop_qos (default best_effort, as
biped-walk --loop-qos: every process runs on this host) is the nodes' qos_reliability, the
reliability of their loop subscriptions (docs/interfaces.md). The nodes load
the system's Fast DDS profile themselves (biped_common/fastdds_profiles.xml); the launch sets it
for `ros2 bag record` too, unless FASTRTPS_DEFAULT_PROFILES_FILE is set.

Any of its processes that exits ends the launch; one that fails (a bad parameter: exit 2) is
named with its code and makes `ros2 launch` exit 1 (docs/interfaces.md). Loads on every Jazzy
`launch` release: no substitution list holds another list (accepted from launch 3.4.5 only).
"""

import os
import time

from ament_index_python.packages import get_package_share_directory
from biped_common.dds import FASTDDS_PROFILES_ENV, fastdds_profiles
from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, EmitEvent, ExecuteProcess, LogInfo,
                            OpaqueFunction, RegisterEventHandler, SetEnvironmentVariable)
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterFile, ParameterValue


class ProcessFailed(RuntimeError):
    """A process of the walk exited with an error: the launch stops and ``ros2 launch`` exits 1."""


def _fail(_context, reason: str):
    # launch returns non-zero only for an exception raised inside the launch (LaunchService.run:
    # 'Caught exception in launch'); a Shutdown event, whatever its reason, returns 0
    raise ProcessFailed(reason)


def check_scenario(context, scenarios: str):
    """``scenario:=`` must name a file of ``scenarios``: launch_ros would only warn about a
    missing parameter file and walk on the nodes' own defaults."""
    name = LaunchConfiguration('scenario').perform(context)
    if not os.path.isfile(os.path.join(scenarios, name + '.yaml')):
        known = sorted(f[:-len('.yaml')] for f in os.listdir(scenarios) if f.endswith('.yaml'))
        raise ProcessFailed(f"scenario:={name}: no {os.path.join(scenarios, name + '.yaml')} "
                            f"(scenarios: {', '.join(known)})")
    return None


def end_the_launch_with(name: str):
    """``OnProcessExit`` action of process ``name``: any exit of it ends the launch.

    Exit 0 (the simulator after ``duration``) shuts the launch down, exit status 0. Any other
    code logs ``<name> exited with code <c>: stopping the launch``, shuts the launch down with
    that reason (the other processes get SIGINT) and raises :class:`ProcessFailed`, so that
    ``ros2 launch`` exits 1 (docs/interfaces.md). An exit during a shutdown already under way
    (the processes the launch stopped itself) changes nothing.
    """
    def on_exit(event, context):
        if context.is_shutdown:
            return None
        code = event.returncode
        if code == 0:
            return [EmitEvent(event=Shutdown(reason=f'{name} finished'))]
        reason = f'{name} exited with code {code}'
        return [LogInfo(msg=f'{reason}: stopping the launch'),
                EmitEvent(event=Shutdown(reason=reason)),
                OpaqueFunction(function=_fail, args=[reason])]
    return on_exit


def readers(without_recorder: int) -> ParameterValue:
    """A reader count: 2 with record:=true (the recorder is every loop topic's 2nd reader;
    biped-walk sets the same), else the node's default. The nodes wait for that many before
    their first state, phase and command, or those would go out before the recorder listens."""
    return ParameterValue(PythonExpression(
        ["2 if '", LaunchConfiguration('record'), "'.lower() in ('true', '1') else ",
         str(without_recorder)]), value_type=int)


def generate_launch_description():
    config = os.path.join(get_package_share_directory('biped_bringup'), 'config')
    loop_qos = LaunchConfiguration('loop_qos')
    # config/scenarios/<scenario>.yaml as one flat list of text and substitutions: launch before
    # 3.4.5 (every Jazzy release up to 3.4.4) refuses a list nested in a substitution's list
    scenario = ParameterFile([os.path.join(config, 'scenarios') + os.sep,
                              LaunchConfiguration('scenario'), '.yaml'])
    sim = Node(package='biped_sim', executable='biped_sim_node', name='biped_sim',
               output='screen',
               parameters=[os.path.join(config, 'biped_sim.yaml'), scenario,
                           {'duration': ParameterValue(LaunchConfiguration('duration'),
                                                       value_type=float),
                            'min_subscribers': readers(0), 'qos_reliability': loop_qos}])
    gait_phase = Node(package='biped_gait_phase', executable='biped_gait_phase_node',
                      name='biped_gait_phase', output='screen',
                      parameters=[os.path.join(config, 'biped_gait_phase.yaml'),
                                  {'min_phase_readers': readers(1),
                                   'qos_reliability': loop_qos}])
    controller = Node(package='biped_impedance_controller',
                      executable='biped_impedance_controller_node',
                      name='biped_impedance_controller', output='screen',
                      parameters=[os.path.join(config, 'biped_impedance_controller.yaml'),
                                  scenario, {'mode': LaunchConfiguration('controller'),
                                             'min_command_readers': readers(1),
                                             'qos_reliability': loop_qos}])
    # opt-in: TF of the legs (base_link -> ... -> l_sole, r_sole) for RViz's RobotModel with
    # fixed frame base_link; a 4th reader of /joint_states at 1 kHz, so it slows the lockstep
    urdf = os.path.join(get_package_share_directory('biped_model'), 'urdf', 'biped.urdf')
    with open(urdf) as fh:
        description = fh.read()
    state_publisher = Node(
        package='robot_state_publisher', executable='robot_state_publisher', output='screen',
        parameters=[{'robot_description': description, 'use_sim_time': True}],
        condition=IfCondition(LaunchConfiguration('robot_state_publisher')))
    record = ExecuteProcess(
        cmd=['ros2', 'bag', 'record', '--all', '--storage', 'mcap', '--use-sim-time',
             '--output', LaunchConfiguration('bag')],
        output='screen', condition=IfCondition(LaunchConfiguration('record')))
    # the system's Fast DDS profile (reliable writers' timing, discovery) for every process,
    # ros2 bag record included (our nodes would set it themselves), unless one is set
    profiles = ([] if os.environ.get(FASTDDS_PROFILES_ENV) else
                [SetEnvironmentVariable(FASTDDS_PROFILES_ENV, str(fastdds_profiles()))])
    return LaunchDescription([
        *profiles,
        DeclareLaunchArgument('scenario', default_value='flat', description='flat | uneven'),
        DeclareLaunchArgument('controller', default_value='impedance',
                              description='impedance | impedance_no_modulation | '
                                          'computed_torque'),
        DeclareLaunchArgument('duration', default_value='12.0',
                              description='simulated seconds (0 = forever)'),
        DeclareLaunchArgument('record', default_value='false',
                              description='true: ros2 bag record every topic into bag:= '
                                          '(mcap), the nodes waiting until it listens'),
        DeclareLaunchArgument('robot_state_publisher', default_value='false',
                              description='also run robot_state_publisher on the URDF (TF of '
                                          'the legs; slows the lockstep loop)'),
        DeclareLaunchArgument('loop_qos', default_value='best_effort',
                              description='best_effort | reliable: the nodes\' loop '
                                          'subscriptions (biped-walk --loop-qos)'),
        DeclareLaunchArgument('bag', default_value=time.strftime('bags/launch_%Y%m%d_%H%M%S'),
                              description='bag directory of record:=true (must not exist)'),
        OpaqueFunction(function=check_scenario, args=[os.path.join(config, 'scenarios')]),
        record, state_publisher, gait_phase, controller, sim,
        # the run ends with the simulator (after `duration`); a recorder, gait-phase node or
        # controller that stops early (a bag that exists, a bad parameter) ends it too: the
        # simulator would otherwise wait for its missing reader or command for ever
        *(RegisterEventHandler(OnProcessExit(target_action=action,
                                             on_exit=end_the_launch_with(name)))
          for name, action in (('biped_sim', sim), ('ros2 bag record', record),
                               ('biped_gait_phase', gait_phase),
                               ('biped_impedance_controller', controller),
                               ('robot_state_publisher', state_publisher))),
    ])
