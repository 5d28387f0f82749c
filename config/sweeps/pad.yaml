# Pad vertical stiffness k_v x nonlinear damping alpha (Eq. 1; defaults 20000 N/m, 0.5 s/m),
# modulated and unmodulated impedance. 'spaced' with an unexpected 1 cm step-down before the 2nd
# footfall, 3.5 s.
#   biped-sweep --spec config/sweeps/pad.yaml --workers 2 --out docs/results/pad \
#       --plot-footing pad_k_v pad_alpha --plot-map pad_k_v pad_alpha peak_force_n
scenario: spaced
duration: 3.5
backend: core
seed: 0
axes:
  controller: [impedance, impedance_no_modulation]
  pad_k_v: [5000, 10000, 20000, 40000, 80000]
  pad_alpha: [0.125, 0.25, 0.5, 1.0, 2.0]
  step_height_m: [-0.01]
  step_strike: [2]
