"""The ``nurbs-cnc`` command line."""
