# Test force scales of the protocol (experiment.protocol --calibration, experiment.study run).
# Calibrated on the R^R prior only (seed 100, 400 random grasps, 300 updates, 2 x 49 test episodes per scale): the scale at which the prior's robust rate falls to 0.7.
# Command: python -m mixadv_ros.experiment.study calibrate --out out/study_cal --workers 2
# Code: commit b798a6a (worktree). Round nut: the prior's robust rate stays at 0.84-0.88 up to
#   7.0 (3.5 x its training scale), so by the rule it is tested at the largest scale measured.
# Measured (test force scale: prior robust rate):
#   bottle: 2.00: 0.897, 3.00: 0.691, 4.00: 0.392, 5.00: 0.258, 6.00: 0.113, 7.00: 0.041
#   t_shape: 1.30: 0.973, 1.95: 0.808, 2.60: 0.685, 3.25: 0.644, 3.90: 0.575, 4.55: 0.493
#   bar: 1.60: 0.711, 2.40: 0.278, 3.20: 0.155, 4.00: 0.041, 4.80: 0.000, 5.60: 0.000
#   half_nut: 1.30: 0.707, 1.95: 0.620, 2.60: 0.630, 3.25: 0.576, 3.90: 0.511, 4.55: 0.467
#   round_nut: 2.00: 0.878, 3.00: 0.857, 4.00: 0.847, 5.00: 0.857, 6.00: 0.837, 7.00: 0.837
test_force_scale:
  bottle: 2.955
  t_shape: 2.521
  bar: 1.621
  half_nut: 1.349
  round_nut: 7.0
