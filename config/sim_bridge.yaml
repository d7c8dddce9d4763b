# The simulated cell (mixadv_ros.nodes.sim_bridge); load with
#   ros2 run mixadv_ros sim_bridge --ros-args --params-file config/sim_bridge.yaml
# The key /**/sim_bridge matches the node in any namespace (e.g. -r __ns:=/cell0).
# These are the node's own defaults; `make run`'s cell sets object: t_shape (README,
# "Run them by hand").
/**/sim_bridge:
  ros__parameters:
    object: bar            # built-in name (bottle, t_shape, bar, half_nut, round_nut) or MJCF path
    seed: 0                # run seed: object poses = EpisodeStreams.from_seed(seed).cell (read-only)
    cell_config: ""        # YAML with the cell's constants; "" = the installed config/cell.yaml
    grasp_timeout: 10.0    # s to wait for grasp_command, then episode/aborted
    force_timeout: 10.0    # s to wait for wrench_command, then episode/aborted
    autostart: true        # run episodes back to back (false: only the reset service starts one)
    max_episodes: 0        # episodes started automatically; 0 = unlimited
    episode_period: 0.0    # s between the end of an episode and the next automatic start
    min_subscribers: 1     # an automatic start waits for this many episode/state subscribers
    max_clock_skew: 300.0  # s a command's stamp may be from this node's clock (read-only)
    pace_to_learner: false # wait for the learner's episode/learned acks before new episodes
    max_unlearned_episodes: 2  # pacing: no new episode while more are unacknowledged
    pace_timeout: 60.0     # pacing: s to wait for acks, then one WARN and go on
