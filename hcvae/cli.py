"""What every command-line tool shares: a user's mistake is one line and exit code 2."""

from __future__ import annotations

import sys
from collections.abc import Callable

from hcvae.checkpoint import CheckpointError
from hcvae.generate import UnknownModelError
from hcvae.recording import RecordingError

USER_ERRORS: tuple[type[BaseException], ...] = (
    RecordingError,
    CheckpointError,
    UnknownModelError,
    FileNotFoundError,
    PermissionError,
    NotADirectoryError,
    IsADirectoryError,
    ValueError,
)


class UsageError(Exception):
    """A user's mistake found by a tool."""


def run_cli(body: Callable[[], object], extra_errors: tuple[type[BaseException], ...] = ()) -> int:
    """Runs body(); user errors print one line on stderr and return 2."""
    try:
        body()
    except (UsageError, *USER_ERRORS, *extra_errors) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return 0
