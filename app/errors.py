"""Errors that mean the user gave bad input (the CLI turns them into exit status 2)."""

from typing import Any, Callable


class UsageError(ValueError):
    """A bad command-line argument or combination of arguments."""


def check_option(option: str, check: Callable[..., Any], *args: Any, note: str = "") -> Any:
    """``check(*args)``, its ValueError turned into a UsageError ``"OPTION: message NOTE"``."""
    try:
        return check(*args)
    except ValueError as exc:
        raise UsageError(f"{option}: {exc}{note}") from None
