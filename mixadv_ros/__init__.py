"""mixadv_ros: robot learning of robust grasps in mixed adversarial/collaborative settings.

Layers: ``cell`` (MuJoCo robot cell), ``learning`` (grasp CNN and Algorithm 1),
``experiment`` (the paper's protocol), ``nodes`` (thin rclpy adapters).
"""

__version__ = "0.1.0"
