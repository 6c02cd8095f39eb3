"""One module per subcommand of the command line, each with its ``arguments(parser)`` and its
``run(args)``: :mod:`bendbench.cli` imports only the one a call names, so a command pays for
the imports it needs and no others."""
