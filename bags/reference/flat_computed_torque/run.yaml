scenario: flat
controller: computed_torque
recorder:
  bag: bags/reference/flat_computed_torque
  wall_s: 12.049
  total: 24037
  lost_reported_by_dds: {}
  topics:
    /clock:
      type: rosgraph_msgs/msg/Clock
      count: 3001
    /controller/status:
      type: diagnostic_msgs/msg/DiagnosticArray
      count: 6
    /foot_contacts:
      type: sensor_msgs/msg/JointState
      count: 3001
    /gait_phase:
      type: diagnostic_msgs/msg/DiagnosticArray
      count: 3001
    /ground_truth/odom:
      type: nav_msgs/msg/Odometry
      count: 3001
    /heel_strike:
      type: diagnostic_msgs/msg/DiagnosticArray
      count: 2
    /joint_commands:
      type: sensor_msgs/msg/JointState
      count: 3001
    /joint_states:
      type: sensor_msgs/msg/JointState
      count: 3001
    /l_foot/wrench:
      type: geometry_msgs/msg/WrenchStamped
      count: 3001
    /r_foot/wrench:
      type: geometry_msgs/msg/WrenchStamped
      count: 3001
    /sim/status:
      type: diagnostic_msgs/msg/DiagnosticArray
      count: 21
duration_s: 3.0
sim_mode: lockstep
composed: false
cpus: null
wall_s: 11.228
ros_domain_id: 73
parameters:
  biped_sim:
    ros__parameters:
      mode: lockstep
      duration: 3.0
      ground_step_x: []
      ground_step_height: []
      initial:
        hip_height: 0.58
        center_com: true
      min_subscribers: 2
  biped_impedance_controller:
    ros__parameters:
      mode: computed_torque
      gait:
        hip_height_m: 0.58
        stand_time_s: 0.5
        first_leg: left
        first_step_length_m: 0.1
        first_swing_s: 0.4
        first_step_height_m: 0.025
        step_length_m: 0.2
        swing_s: 0.8
        step_height_m: 0.05
        weight_acceptance_s: 0.1
        n_steps: 12
        touchdown_speed_m_s: 0.25
        max_reach_below_m: 0.04
        horizontal_start_fraction: 0.1
        horizontal_fraction: 0.8
        pad_thickness_m: 0.01
        stance_compression_m: 0.002
        plan_dt_s: 0.005
      min_command_readers: 2
  biped_gait_phase:
    ros__parameters:
      min_phase_readers: 2
