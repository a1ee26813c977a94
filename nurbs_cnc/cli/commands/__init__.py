"""One module per ``nurbs-cnc`` subcommand; each defines ``register(subparsers)``."""
