"""Learning layer (no ROS): grasp CNN, policy, rewards, force classifier, checkpoints.

Modules
-------
grasp_net
    The AlexNet-style grasp CNN W: patch mode (Ng patches -> Ng x Na scores) and a
    dense, fully convolutional mode over the whole image.
policy
    Patch sampling, the greedy grasp policy pi^R and the exploration rule.
rewards
    Eq. 2 / Eq. 4 of the paper and the mapping of a reward to the CNN's training target.
force_classifier
    Classification of the second agent's force as adversarial or collaborative by
    voting over predicted rewards in s+ and s++ (the paper's contribution), and the
    always-adversarial baseline rule.
checkpoints
    Safe (never unpickled) save/load of network weights and training metadata.
"""
