# Foot force sensor delay (whole 1 ms control periods) x noise sigma (seeded per cell), modulated
# and unmodulated impedance. 'spaced' with an unexpected 1 cm step-down before the 2nd footfall,
# 3.5 s.
#   biped-sweep --spec config/sweeps/sensor.yaml --workers 2 --out docs/results/sensor \
#       --plot-footing sensor_delay_ms sensor_noise_n
scenario: spaced
duration: 3.5
backend: core
seed: 0
axes:
  controller: [impedance, impedance_no_modulation]
  sensor_delay_ms: [0, 2, 4, 6, 8, 10]
  sensor_noise_n: [0, 2, 5, 10, 20, 40]
  step_height_m: [-0.01]
  step_strike: [2]
