"""The project's own launcher (there is no ros2 launch here): process supervision and the
`nurbs-cnc run` orchestration."""
