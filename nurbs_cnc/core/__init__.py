"""Pure numpy/scipy core, in pipeline order: geometry -> fitting -> interpolation ->
kinematics -> feed -> control. No module under here imports rclpy."""
