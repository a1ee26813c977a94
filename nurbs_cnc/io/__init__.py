"""File and message formats (pure: no rclpy): CL files, the toolpath and feed-profile documents."""
