# Modulation damping ratio zeta (set at the heel strike), 1 ... 100 log-spaced, for the project's
# modulation (zeta and the weight-acceptance mass and stiffness) and the paper-literal one (only
# zeta changes). Flat ground with gaps ('spaced'), an unexpected 1 cm step-down before the 2nd
# footfall (t ~ 1.9 s); 3.5 s covers it and ~1.5 s after.
#   biped-sweep --spec config/sweeps/zeta.yaml --workers 2 --out docs/results/zeta \
#       --plot-curve modulation_damping_ratio
scenario: spaced
duration: 3.5
backend: core
seed: 0
axes:
  controller: [impedance, paper_literal]
  modulation_damping_ratio: {start: 1, stop: 100, num: 12, log: true}
  step_height_m: [-0.01]
  step_strike: [2]
