# The learner node (mixadv_ros.nodes.learner): Algorithm 1 over the episode topics.
# Defaults follow the paper (M = 10 episodes per iteration, 25 unclassified iterations).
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
    checkpoint: "~/.ros/mixadv_ros/learner.safetensors"  # + .data/.pending files beside it
    max_iterations: 0             # stop learning after this many iterations; 0 = never
    assembly_timeout: 60.0        # s an incomplete episode may wait for missing parts
