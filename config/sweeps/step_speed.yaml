# Step height x touchdown speed, four controllers (docs/results/README.md, "Step height x
# touchdown speed"). An unexpected ground step in the gap before the 2nd footfall (t ~ 1.85 s on
# 'spaced'); 3.5 s covers that strike, its weight acceptance and ~1.5 s to see a fall.
#   biped-sweep --spec config/sweeps/step_speed.yaml --workers 2 --out docs/results/step_speed \
#       --plot-footing step_height_m touchdown_speed_m_s
#   python -m biped_bringup.sweep_margins docs/results/step_speed   # the margins table
scenario: spaced
duration: 3.5
backend: core
seed: 0
# the first axis varies slowest and cells run in grid order: the default touchdown speed first
# (the margins table), then the others
axes:
  touchdown_speed_m_s: [0.25, 0.1, 0.175, 0.35, 0.5]         # default 0.25
  controller: [impedance, paper_literal, impedance_no_modulation, computed_torque]
  step_height_m: {start: -0.04, stop: 0.04, step: 0.005}     # 17 values, ends included
  step_strike: [2]
