"""The ``hybrid`` command line: one module per subcommand, each exposing
``add_parser(subparsers)`` that registers its parser and sets ``func``."""
