"""What every command-line tool shares: a user's mistake is one line on stderr and exit
code 2, never a traceback."""

from __future__ import annotations

import argparse
import atexit
import logging
import os
import sys
import threading
from collections.abc import Callable
from typing import NoReturn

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


def exit_process(code: int) -> NoReturn:
    """Ends the process with exit status `code` as the interpreter's own exit does, less
    its teardown: the exit handlers (`atexit`: logging's flush, temporary folders, Ray's
    and multiprocessing's shutdown) run and the standard streams are flushed, and the
    modules are then not torn down one by one. That teardown (torch's, Drake's and
    scipy's objects and libraries freed, their C++ destructors) is a large part of a
    single letter's run (bench/bench_startup.py gives its share), and nothing of a
    command needs it: every file is written and closed before, atomically. Where another
    thread that the interpreter would wait for is still running, or a tracer or profiler
    is set (coverage, cProfile write their results at teardown), it exits as usual."""
    waited_for = [
        t
        for t in threading.enumerate()
        if t is not threading.main_thread() and not t.daemon and t.is_alive()
    ]
    run_exit_handlers = getattr(atexit, "_run_exitfuncs", None)  # CPython's own
    if waited_for or sys.gettrace() or sys.getprofile() or run_exit_handlers is None:
        sys.exit(code)
    run_exit_handlers()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing more to say
            pass
    os._exit(code)


def run_and_exit(main: Callable[[], object]) -> NoReturn:
    """A command's process: runs `main` and ends with its exit status, whether returned
    or raised (argparse's --help and refusals raise SystemExit), by `exit_process`. An
    error that is not a user's goes out as a traceback, by the interpreter's own exit."""
    try:
        code = main()
    except SystemExit as e:
        code = e.code
    if code is None or isinstance(code, int):
        exit_process(code or 0)
    print(code, file=sys.stderr)  # SystemExit("message"), as the interpreter shows it
    exit_process(1)
