"""Ctrl-C and SIGTERM at any moment of a command, from its first line of forage's code (while the
command line is built, a second on a busy machine): status 130 or 143 and one ``error:`` line,
never a traceback. Earlier, in Python's own start-up (its site module, runpy finding forage: the
first few tens of milliseconds), forage has no say: the signal ends the process as Python ends
any (no output for SIGTERM; Python's KeyboardInterrupt report for SIGINT, which names none of
forage's files). The tests start each command with SIGINT ignored in pytest itself, as a
background job gets it: the child must still see the signal (support/processes.py)."""

from __future__ import annotations

import contextlib
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import forage
from support.processes import forage_process, session_processes

# Moments after the start, in s: before Python runs, while it imports, while the parser is
# built (about 1 s on a busy machine), and once the run goes.
DELAYS_S = (0.0, 0.01, 0.03, 0.06, 0.1, 0.2, 0.35, 0.5, 0.7, 1.0, 1.5)
LONG_RUN = [
    "run",
    "--duration",
    "36000",
    "--robots",
    "30",
    "--targets",
    "20000",
    "--arena-size",
    "100",
    "--quiet",
]  # minutes
SAID = {signal.SIGINT: "error: interrupted", signal.SIGTERM: "error: terminated (SIGTERM)"}
PACKAGE = Path(forage.__file__).resolve().parent


def frames_of_forage(report: str) -> list[str]:
    """The files of a traceback ``report`` that are forage's own (its package's modules; not the
    console script, whose folder a user's clone may well name forage too)."""
    files = re.findall(r'File "([^"]+)"', report)
    return [f for f in files if Path(f).resolve().is_relative_to(PACKAGE)]


@contextlib.contextmanager
def sigint_ignored():
    """pytest as a background job of a script: SIGINT ignored, inherited by every child."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_at_any_moment_of_the_start_is_a_clean_stop(stop):
    outcomes = []
    for delay in DELAYS_S:
        with sigint_ignored():
            process = forage_process(LONG_RUN, start_new_session=True)
        time.sleep(delay)
        process.send_signal(stop)
        try:
            _, err = process.communicate(timeout=120)
        finally:
            if process.poll() is None:
                process.kill()
        outcomes.append(process.returncode)
        if process.returncode == 128 + stop:  # forage's handling: one line
            assert err.strip().splitlines() == [SAID[stop]], (delay, err)
            continue
        assert frames_of_forage(err) == [], (delay, err)  # Python's own start-up
        if stop == signal.SIGTERM:
            assert (process.returncode, err) == (-stop, ""), (delay, err)
        else:
            assert err == "" or err.rstrip().endswith("KeyboardInterrupt"), (delay, err)
    assert 128 + stop in outcomes  # the handled case did happen (once Python runs, always)


def test_the_process_table_reads_a_command_line_that_is_not_utf8():
    """Another user's process may have any bytes in its command line."""
    sleeper = subprocess.Popen(
        [sys.executable, "-c", "import time; time.sleep(60)", b"caf\xe9 \xff"],
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 60
        while not any("caf" in c for _, c in session_processes(sleeper.pid).values()):
            assert time.monotonic() < deadline
            time.sleep(0.01)
        (command,) = [c for _, c in session_processes(sleeper.pid).values()]
        assert command.endswith("caf\ufffd \ufffd ")
    finally:
        sleeper.kill()
        sleeper.wait()


def test_a_frame_of_forage_is_told_from_a_folder_named_forage():
    """frames_of_forage, on which the test above relies: the console script in a clone named
    forage is not forage's code; a module of the package is."""
    script = 'File "/home/u/forage/.venv/bin/forage", line 3, in <module>'
    run = PACKAGE / "cli" / "run.py"
    module = f'File "{run}", line 9, in main'
    assert frames_of_forage(f"Traceback:\n  {script}\n") == []
    assert frames_of_forage(f"Traceback:\n  {script}\n  {module}\n") == [str(run)]
