"""Errors that mean the user gave bad input (the CLI turns them into exit status 2)."""


class UsageError(ValueError):
    """A bad command-line argument or combination of arguments."""
