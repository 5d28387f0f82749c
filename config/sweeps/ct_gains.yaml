# Computed torque: stance x swing hip/knee natural frequency (defaults 50 and 100 rad/s; the
# impedance swing runs at 25 rad/s) on flat ground with gaps ('spaced'), 5 s = 4 strikes.
#   biped-sweep --spec config/sweeps/ct_gains.yaml --workers 2 --out docs/results/ct_gains \
#       --plot-footing ct_swing_wn ct_stance_wn --plot-map ct_swing_wn ct_stance_wn fall_time_s \
#       --plot-map ct_swing_wn ct_stance_wn steps
scenario: spaced
duration: 5.0
backend: core
seed: 0
axes:
  controller: [computed_torque]
  ct_stance_wn: [12.5, 25, 50, 100, 200]
  ct_swing_wn: [12.5, 25, 50, 100, 200]
