"""What every command-line tool shares: a user's mistake is one line on stderr and exit
code 2, never a traceback."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable

# The errors a user's input causes. Each package's own user errors (a bad recording, an
# unknown model, a checkpoint of another format, a point out of reach) subclass ValueError.
USER_ERRORS: tuple[type[BaseException], ...] = (
    ValueError,
    FileNotFoundError,
    PermissionError,
    NotADirectoryError,
    IsADirectoryError,
)


class UsageError(Exception):
    """A user's mistake found by a tool."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser whose errors (an unknown flag, a value of the wrong type) are one
    line and exit 2, as every other refusal of the tools is; the usage is --help's."""

    def error(self, message: str):
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")

    def _get_values(self, action, arg_strings):
        # argparse drops a value of "--" (its end-of-options marker) and hands the
        # option an empty list, whatever its type: a value is asked for instead
        if action.option_strings and action.nargs is None and arg_strings == ["--"]:
            self.error(f"argument {'/'.join(action.option_strings)}: expected a value, got '--'")
        return super()._get_values(action, arg_strings)


class _DropMessage(logging.Filter):
    def __init__(self, text: str):
        super().__init__()
        self.text = text

    def filter(self, record: logging.LogRecord) -> bool:
        return self.text not in record.getMessage()


def quiet_known_warnings() -> None:
    """Drops the one Drake warning that every run would print: Drake 1.51.1 (the newest
    wheel for Python 3.11) warns on every plant that TAMSI is deprecated, and TAMSI is the
    station's default contact solver (docs/DESIGN.md says why). Called by the CLIs, so
    that a user's error stays one line; a library import changes no logging."""
    logger = logging.getLogger("drake")
    if not any(isinstance(f, _DropMessage) for f in logger.filters):
        logger.addFilter(_DropMessage("TAMSI solver is deprecated"))


def run_cli(body: Callable[[], object], extra_errors: tuple[type[BaseException], ...] = ()) -> int:
    """Runs body(); user errors print one line on stderr and return 2. A body that returns
    an exit status (one that reported its own refusals) has it returned."""
    quiet_known_warnings()
    try:
        code = body()
    except (UsageError, *USER_ERRORS, *extra_errors) as e:
        message = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        print(f"error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return code if isinstance(code, int) else 0
