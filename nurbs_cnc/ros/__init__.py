"""Thin rclpy nodes over the core. Start rclpy only through :mod:`nurbs_cnc.ros.environment`."""
