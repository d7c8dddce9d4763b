# The learner node (mixadv_ros.nodes.learner): Algorithm 1 over the episode topics.
# Defaults follow the paper (M = 10 episodes per iteration, 25 unclassified iterations).
# `learner --help` describes every parameter.
/learner:
  ros__parameters:
    cells: ["/cell0"]             # namespaces of the cells whose episodes are learned from
    kind: mixed                   # mixed (force classification) | baseline (all adversarial)
    episodes_per_iteration: 10    # M: observed transitions per update of W
    unclassified_iterations: 25   # first iterations call every force adversarial
    updates_per_iteration: 12     # gradient steps per update
    learning_rate: 0.001          # Adam
    seed: 0                       # learner seed (votes, augmentation, batches, fresh net)
    initial_weights: ""           # checkpoint to start from (the R^R prior); "" = fresh net
    patch_size: 0                 # px of the CNN's patch; 0 = initial_weights' (fresh: 64)
    checkpoint: "~/.ros/mixadv_ros/learner.safetensors"  # + .data/.pending files beside it
    max_iterations: 0             # stop learning after this many iterations; 0 = never
    assembly_timeout: 60.0        # s an incomplete episode may wait for missing parts
    max_open_episodes: 64         # open episodes per cell before the oldest is dropped
    max_clock_skew: 300.0         # s a stamp may differ from the node's clock (.inf: off)
    max_queued_transitions: 64    # transitions waiting to be learned before drops
    alpha: 1.0                    # Eq. 2 trade-off
    batch_size: 64                # records per gradient step
    weight_decay: 0.0001          # Adam's weight decay
    augment: true                 # mirror patches at random
    vote_samples: 17              # grasp samples of the force classification vote
    vote_sigma_px: 9.0            # px: sigma of the vote samples around the held config
    vote_min_gain: -1.0           # collaborative only if R(s++) > R(s+) + this; < 0: >=
    vote_tolerance: -1.0          # collaborative if R(s++) >= R(s+) - this; < 0: none
    vote_rescale: 1.0             # magnification of s+, s++ undone before the vote; 1: none
    vote_weights: current         # the vote's R: current (trained net) | prior (initial_weights)
    vote_head: reward             # the vote's output: reward (R) | hold (factored net's P(hold|lift))
    vote_view: lifted             # the vote's view: lifted (s+, s++) | table (s, registered)
    lifted_magnification: 0.0     # lifted / table size of the object (sim: 1.222); table view
    lifted_views: false           # also learn each recorded force's outcome on s+ at a^{R+}
    force_rule: vote              # the oracle rules need data no topic carries
