"""nurbs_cnc: a simulated 5-axis CNC as a ROS 2 node graph (after A. Siu, UBC 2011).

Layers, imported in one direction only: ``cli`` -> ``ros`` / ``analysis`` -> ``pipeline`` ->
``bag``, ``examples`` -> ``io`` -> ``core`` (pure numpy/scipy; never imports rclpy). The README's
layer table gives each; test/test_layers.py checks the imports.
"""
__version__ = "0.1.0"
