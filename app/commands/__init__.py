"""One module per ``recna`` subcommand.

Each module defines ``NAME`` (the subcommand), ``HELP`` (one line), ``add_arguments(parser)``
and ``run(args) -> int``; it may define ``ERRORS``, a tuple of exception types that mean bad
input (the CLI prints their message on one line and exits 2). The CLI discovers the modules
in this package, so adding a command is adding a file.
"""
