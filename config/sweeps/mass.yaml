# Model mismatch: the controller's base mass off by -30 ... +30 %, modulated and unmodulated
# impedance. 'spaced' with an unexpected 1 cm step-down before the 2nd footfall, 3.5 s.
#   biped-sweep --spec config/sweeps/mass.yaml --workers 2 --out docs/results/mass \
#       --plot-footing base_mass_error_pct controller --plot-curve base_mass_error_pct
scenario: spaced
duration: 3.5
backend: core
seed: 0
axes:
  controller: [impedance, impedance_no_modulation]
  base_mass_error_pct: [-30, -20, -10, 0, 10, 20, 30]
  step_height_m: [-0.01]
  step_strike: [2]
