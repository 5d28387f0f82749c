# Gait-phase detector node (biped_gait_phase_node). Doubles need a decimal point.
# Contact per foot: Schmitt trigger on heel + toe vertical pad force with a hold time.
biped_gait_phase:
  ros__parameters:
    use_sim_time: true          # node clock = the samples' stamps (StampClock), no /clock
    make_threshold_n: 15.0      # load that starts a contact [N] (static stance: ~90 N per foot)
    break_threshold_n: 3.0      # load that ends a contact [N], must be below make_threshold_n
    min_hold_s: 0.002           # a threshold must hold this long before contact changes [s]
    bounce_timeout_s: 0.2       # weight-accepting foot off longer than this swings again [s]
    max_gap_s: 0.01             # sample spacing above this is counted as a gap [s]
    status_period_s: 1.0        # /gait_phase/status period [s wall]; a change goes out at once
    fast_cdr: true              # messages as CDR bytes (biped_common.fastcdr); false: rclpy
    qos_reliability: reliable    # loop subscriptions; best_effort for lossy realtime links
