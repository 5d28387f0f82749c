# Simulator node (biped_sim_node). Doubles need a decimal point (a YAML 100 is an integer).
# Every parameter is read once at start-up (read-only); ranges: `ros2 param describe`.
biped_sim:
  ros__parameters:
    mode: lockstep              # lockstep | realtime
    # integrator (biped_sim.simulator.SimParams); control period = dt * steps_per_control
    dt: 0.0005                  # physics step [s]
    steps_per_control: 2        # torque held for this many steps (control period 1 ms)
    torque_limit: 300.0         # |tau| saturation [N m]
    gravity: 9.81               # [m/s^2]
    implicit_stiffness: 0.0     # 0 symplectic pad springs .. 1 implicit Euler
    # stops enforcing the URDF's joint limits (biped_sim.joint_limits); stiffness 0 = off
    joint_limit_stiffness: 10000.0  # [N m/rad]
    joint_limit_damping: 20.0   # [N m s/rad]
    # ground contact of knees, hip and torso top (biped_sim.body_contact); stiffness 0 = off
    body_contact_stiffness: 50000.0  # [N/m]
    body_contact_damping: 500.0  # [N s/m]
    body_contact_friction: 0.8  # Coulomb mu
    # pad model, Table 2 of the paper (biped_sim.contact.PadParams)
    pad:
      alpha: 0.5                # Eq. 1 nonlinear damping [s/m]
      k_v: 20000.0              # vertical stiffness at heel and toe [N/m]
      k_h: 150000.0             # horizontal stiffness at the toe [N/m]
      b_h: 1000.0               # horizontal damping at the toe [N s/m]
      t_pad: 0.01               # pad thickness [m]
    # foot force sensor (on /foot_contacts loads and the foot wrenches, never the physics)
    sensor:
      noise_n: 0.0              # sigma of each load cell / shear reading [N]
      delay_ms: 0.0             # delay, rounded to whole control periods [ms]
      seed: 0                   # noise seed (a run repeats bit for bit)
    # ground: step i starts at ground_step_x[i] with height ground_step_height[i] (0 before
    # the first); empty lists = flat. Paper's uneven ground, e.g. [0.18, 0.3] / [-0.01, 0.01]
    ground_step_x: []
    ground_step_height: []
    # initial state: standing on both feet at the static pad compression, at rest
    initial:
      hip_height: 0.58          # hip axis height [m]
      foot_x: [0.0, 0.0]        # sole-centre x of left, right foot [m]
      base_x: 0.0               # hip axis x [m]
      center_com: true          # true: put the centre of mass above the feet instead
      drop_height: 0.0          # > 0: start this much higher and drop onto the pads [m]
    # lockstep protocol
    command_timeout: 1.0        # wall s without an answer (after the first) -> timeout
    timeout_fallback: damped_hold  # zero_torque | hold_last | damped_hold
    on_command_loss: continue   # continue (simulate on with the fallback) | stop (exit 3)
    lost_step_period: 0.01      # commands lost: wall s between fallback steps
    realtime_max_hold_steps: 0  # realtime: hold a command at most this many periods (0 = off)
    fallback_damping: 5.0       # damped_hold joint damping [N m s/rad]
    fallback_effort_limit: 40.0  # damped_hold's torque bound [N m] (holds the robot's weight)
    startup_republish_period: 0.5  # re-publish state 0 until the first command [s wall]
    duration: 0.0               # simulated seconds, then exit 0; 0 = run forever
    # realtime mode
    real_time_factor: 1.0       # simulated s per wall s
    realtime_wait_for_command: true
    clock_period: 0.01          # /clock at 100 Hz of sim time (and the last state); 0 = every state
    status_period: 0.5          # /sim/status period [s wall]
    min_subscribers: 0          # hold the first state until each state topic has this many
    progress_period: 1.0        # log "t_sim=..." every this many simulated seconds
    summary_file: ''            # end-of-run summary as JSON to this file; '' = none
    fast_cdr: true              # messages as CDR bytes (biped_common.fastcdr); false: rclpy
    qos_reliability: reliable    # loop subscriptions; best_effort for lossy realtime links
    cpu_latency_us: -1          # PM QoS wake-up bound held while running [us]; 0 = idle cores
                                # poll (faster 3-process lockstep, needs root); -1 = none
    
