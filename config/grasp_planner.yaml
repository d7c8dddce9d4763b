# The grasp planner node (mixadv_ros.nodes.grasp_planner), one per cell namespace.
/**/grasp_planner:
  ros__parameters:
    seed: 0                       # run seed; the policy stream is role_seeds(seed)[1]
    num_patches: 128              # Ng candidate patches per grasp (paper: 128)
    candidates: sampled_dense     # sampled_dense (the paper's Ng centres on the 8 px grid,
                                  # one dense pass) | sampled (paper, patch by patch) | dense
    exploration: after_failure    # after_failure (paper) | "off" (greedy) | epsilon
                                  # (quote "off": YAML reads a bare off as false)
    epsilon: 0.1                  # random-grasp probability under exploration=epsilon
    initial_weights: ""           # checkpoint served until /weights arrive; "" = fresh net
    patch_size: 0                 # px of the CNN's patch; 0 = initial_weights' (fresh: 64)
    sync_weights: false           # plan episode e only with weights of iteration >= e // M
    episodes_per_iteration: 10    # M of the learner (for sync_weights)
    terminal_wait: 1.0            # s a state waits for the previous episode's terminal
    sync_timeout: 5.0             # s a state waits for its iteration's weights (sync_weights)
    debug_image: false            # publish ~/debug_image (state + chosen grasp)
    max_clock_skew: 300.0         # s a state's stamp may be from this node's clock
