# The robot cell's constants (mixadv_ros.cell.CellConfig). Times s, lengths m, forces N.
# Defaults follow the paper and the authors' code; every key is optional.
cell:
  image_size: 285
  camera_height: 2.0
  field_of_view: 0.5
  position_range: 0.03
  yaw_range: 0.7853981633974483  # +-45 deg
  lift_height: 0.30
  lift_target: 0.36
  settle_time: 1.0      # s+ rendered 1 s after the lift: the object has come to rest
  force_duration: 0.4
  post_force_time: 1.0  # s++ rendered 1 s after the push, at the same rest as s+
  scene:
    timestep: 0.002
    grip_force: 15.0
    object_friction: 1.0
    pad_friction: 1.0
forces:
  base: 3.5      # F ~ base * force_scale(object) * U(low, high)
  low: 1.0
  high: 2.9
