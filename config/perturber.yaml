# The second agent (mixadv_ros.nodes.perturber); load with
#   ros2 run mixadv_ros perturber --ros-args --params-file config/perturber.yaml
# The key /**/perturber matches the node in any namespace (e.g. -r __ns:=/cell0).
# These are the node's own defaults (the paper's random agent); `make run`'s second agent
# is mode: person, help_cap: 0.9, help_mode: reseat, object: t_shape (README, "Run them
# by hand").
/**/perturber:
  ros__parameters:
    mode: random           # random | adversarial | collaborative | mixed | person | teleop
    p_help: 0.5            # mixed: probability of helping
    help_lever: 0.04       # person: helps with probability min(help_cap, |lever arm| / help_lever)
    help_cap: 1.0          # person: its largest probability of helping (1: every grasp
                           # beyond help_lever is helped)
    help_mode: push        # collaborative/mixed/person: push (at the centre of mass) or
                           # reseat (the second hand; wrench_command in frame helper_hand)
    attack_mode: twist     # adversarial/mixed/person: twist (a push beyond the centre of
                           # mass) or pull (the second hand pulls the object through the
                           # fingers; wrench_command in frame pulling_hand)
    # help_band: [low, high]  # collaborative/mixed/person: a help is U(low, high) x
    #                         # force_base x scale; unset = learning.agents.DEFAULT_HELP_BAND
    seed: 0                # run seed: forces = EpisodeStreams.from_seed(seed).agent (read-only)
    # F ~ force_base * scale * U(force_low, force_high). Unset, the three come from the
    # forces section of config/cell.yaml (3.5 N, 1.0, 2.9), so set them here only to
    # depart from the cell's calibration:
    # force_base: 3.5
    # force_low: 1.0
    # force_high: 2.9
    force_scale: 0.0       # per-object scale; 0 = the object's force_scale
    object: bar            # whose force_scale applies when force_scale is 0
    teleop_window: 5.0     # teleop: s after episode/held to wait for the operator
    teleop_gain: 20.0      # teleop: N per m/s of cmd_vel linear.x / linear.y
    lever_arm_timeout: 1.0 # s to wait for ground_truth/lever_arm (all modes but random and
                           # teleop); 0 on a real cell, which sends none: act at once
