"""Topic and frame names shared by every node (docs/interfaces.md's topic table mirrors this
file)."""

CLOCK = '/clock'
JOINT_STATES = '/joint_states'            # sensor_msgs/JointState, 6 actuated joints
JOINT_COMMANDS = '/joint_commands'        # sensor_msgs/JointState: name + effort, stamp of state
FOOT_WRENCH = {'left': '/l_foot/wrench', 'right': '/r_foot/wrench'}  # WrenchStamped, sole
FOOT_CONTACTS = '/foot_contacts'          # sensor_msgs/JointState: l_heel, l_toe, r_heel, r_toe
GROUND_TRUTH_ODOM = '/ground_truth/odom'  # nav_msgs/Odometry, odom -> base_link, ground truth
GAIT_PHASE = '/gait_phase'                # diagnostic_msgs/DiagnosticArray, one status per leg
HEEL_STRIKE = '/heel_strike'              # diagnostic_msgs/DiagnosticArray, one status per event
SIM_STATUS = '/sim/status'                # diagnostic_msgs/DiagnosticArray, simulator health
CONTROLLER_STATUS = '/controller/status'  # diagnostic_msgs/DiagnosticArray, controller health
GAIT_PHASE_STATUS = '/gait_phase/status'  # diagnostic_msgs/DiagnosticArray, gait-phase health
ROBOT_MARKERS = '/robot_markers'          # visualization_msgs/MarkerArray, biped_markers_node
FOOT_HEIGHTS = '/foot_heights'            # sensor_msgs/JointState, sole point heights, pad forces

ODOM_FRAME = 'odom'
BASE_FRAME = 'base_link'
SOLE_FRAME = {'left': 'l_sole', 'right': 'r_sole'}
CONTACT_POINT_NAMES = ('l_heel', 'l_toe', 'r_heel', 'r_toe')
LEG_STATUS_NAME = {'left': 'left_leg', 'right': 'right_leg'}

#: ``qos_reliability`` of a node's loop subscriptions (biped_common.qos_ros builds the QoS)
RELIABILITY_CHOICES = ('reliable', 'best_effort')
