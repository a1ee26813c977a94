"""One module per ROS executable; each defines ``main(args=None)``."""
