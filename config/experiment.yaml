# Test force scales of the protocol (experiment.protocol --calibration, experiment.study run).
# Calibrated on the R^R prior only (seed 100, 400 random grasps, 300 updates, 2 x 49 test episodes per scale): the scale at which the prior's robust rate falls to 0.7.
# Command: python -m mixadv_ros.experiment.study calibrate --from-log /work/r1_frozen/out/study_cal/log.txt --objects bottle t_shape bar half_nut --out /work/r1_frozen/out/study_cal_b --calibration config/experiment.yaml
# Measured by: python -m mixadv_ros.experiment.study calibrate --out out/study_cal --workers 2
#   (code of commit b798a6a, run in a worktree; its log is what --from-log reads)
# Measured (test force scale: prior robust rate):
#   t_shape: 1.30: 0.973, 1.95: 0.808, 2.60: 0.685, 3.25: 0.644, 3.90: 0.575, 4.55: 0.493
#   bottle: 2.00: 0.897, 3.00: 0.691, 4.00: 0.392, 5.00: 0.258, 6.00: 0.113, 7.00: 0.041
#   bar: 1.60: 0.711, 2.40: 0.278, 3.20: 0.155, 4.00: 0.041, 4.80: 0.000, 5.60: 0.000
#   half_nut: 1.30: 0.707, 1.95: 0.620, 2.60: 0.630, 3.25: 0.576, 3.90: 0.511, 4.55: 0.467
test_force_scale:
  t_shape: 2.521
  bottle: 2.955
  bar: 1.621
  half_nut: 1.349
