"""How a command's process ends (`hcvae_common.cli.exit_process`, `run_and_exit`): with
its exit status, its exit handlers run and its output flushed, and without the
interpreter's teardown, unless something needs that teardown."""

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# A command whose process ends through run_and_exit. It writes to stdout without a newline
# (a pipe: block-buffered, lost unless flushed), registers an exit handler, and holds an
# object whose finaliser only the interpreter's teardown runs.
CHILD = """
import atexit, sys, threading, time
from pathlib import Path
from hcvae_common.cli import run_and_exit

out = Path(sys.argv[1])

class TornDown:
    def __del__(self):
        (out / "torn_down").write_text("")

held = TornDown()
atexit.register(lambda: (out / "exit_handler").write_text(""))
{setup}
sys.stdout.write("written")
run_and_exit(lambda: {body})
"""


def _child(tmp_path, body, setup=""):
    code = textwrap.dedent(CHILD).format(setup=setup, body=body)
    return subprocess.run(
        [sys.executable, "-c", code, str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
    )


@pytest.mark.parametrize("status", [0, 2, 130])
def test_the_status_output_and_exit_handlers_survive_without_the_teardown(tmp_path, status):
    r = _child(tmp_path, status)
    assert r.returncode == status, r.stderr
    assert r.stdout == "written"
    assert (tmp_path / "exit_handler").exists()
    assert not (tmp_path / "torn_down").exists()  # the teardown was skipped


def test_a_raised_exit_status_is_the_process_status(tmp_path):
    """argparse's --help and refusals raise SystemExit; sys.exit(message) prints it."""
    assert _child(tmp_path, "sys.exit(2)").returncode == 2
    assert _child(tmp_path, "sys.exit()").returncode == 0
    r = _child(tmp_path, "sys.exit('error: no such letter')")
    assert r.returncode == 1 and r.stderr.strip() == "error: no such letter"
    assert (tmp_path / "exit_handler").exists()


def test_an_error_that_is_not_the_users_is_a_traceback(tmp_path):
    r = _child(tmp_path, "1 / 0")
    assert r.returncode == 1 and "ZeroDivisionError" in r.stderr


def test_a_running_thread_is_waited_for_as_the_interpreter_does(tmp_path):
    setup = (
        "threading.Thread(target=lambda: (time.sleep(0.5), "
        "(out / 'thread_done').write_text(''))).start()"
    )
    r = _child(tmp_path, 3, setup=setup)
    assert r.returncode == 3, r.stderr
    assert (tmp_path / "thread_done").exists()
    assert (tmp_path / "torn_down").exists()  # the usual exit, teardown included


def test_a_profiler_gets_the_usual_exit_to_write_its_results(tmp_path):
    """cProfile (as coverage) writes its results as the interpreter exits."""
    script = tmp_path / "command.py"
    script.write_text(textwrap.dedent(CHILD).format(setup="", body=0))
    stats = tmp_path / "profile.out"
    r = subprocess.run(
        [sys.executable, "-m", "cProfile", "-o", str(stats), str(script), str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
    assert stats.stat().st_size > 0
