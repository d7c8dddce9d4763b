"""The ROS glue the nodes share: the topic contract in code, message conversion, transition assembly
from the episode topics, and the node runtime (parameters, start and clean stop)."""
