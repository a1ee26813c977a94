"""nurbs_cnc: a simulated 5-axis CNC as a ROS 2 node graph (after A. Siu, UBC 2011).

Layers, imported in one direction only: ``nurbs_cnc.ros`` -> ``nurbs_cnc.pipeline`` ->
``nurbs_cnc.core`` (pure numpy/scipy; never imports rclpy).
"""
__version__ = "0.1.0"
