# Walking controller (biped_impedance_controller_node). Defaults mirror ControllerParams and
# GaitParams; doubles need a decimal point.
biped_impedance_controller:
  ros__parameters:
    use_sim_time: true              # node clock = the inputs' stamps (StampClock), no /clock
    mode: impedance                 # impedance | impedance_no_modulation | computed_torque
    # mode impedance, the foot impedance at the strike: weight_acceptance (wa_mass,
    # wa_natural_frequency at modulation_damping_ratio) | paper_literal (swing M, K; only the
    # damping ratio changes, Section 3.4)
    modulation: weight_acceptance
    control_period_s: 0.001
    swing_mass: [1.0, 1.0, 0.02]
    swing_natural_frequency: [25.0, 25.0, 25.0]
    swing_damping_ratio: 1.0
    modulation_damping_ratio: 50.0  # x critical, at heel strike (Section 3.4)
    wa_mass: [0.2, 0.2, 0.01]
    wa_natural_frequency: [25.0, 25.0, 25.0]
    target_weight_fraction: 0.85
    base_mass: [16.0, 16.0, 1.0]
    base_natural_frequency: [8.0, 10.0, 10.0]
    base_damping_ratio: 1.0
    ct_natural_frequency: [50.0, 50.0, 400.0]  # stance leg: hip, knee, ankle [rad/s]
    ct_swing_natural_frequency: [100.0, 100.0, 400.0]  # swinging / weight-accepting leg
    ct_damping_ratio: 1.0
    torque_limit: 300.0
    fall_height_m: 0.35
    fall_pitch_rad: 0.7
    strike_timeout_s: 0.3
    min_weight_acceptance_s: 0.05
    min_swing_fraction: 0.3
    force_filter_hz: 20.0
    cop_margin_m: 0.01
    # model mismatch: controller's base mass off by this much (the simulated robot unchanged) [%]
    model_base_mass_error_pct: 0.0
    status_period_steps: 500
    max_pending_steps: 50
    fast_cdr: true                  # messages as CDR bytes (biped_common.fastcdr); false: rclpy
    qos_reliability: reliable    # loop subscriptions; best_effort for lossy realtime links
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
