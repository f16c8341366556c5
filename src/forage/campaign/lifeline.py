"""Helper processes that die with the campaign that started them.

A campaign's local workers are forked by the fork server, not by the campaign's own process, and
each holds pipes that keep the fork server, the resource tracker and itself alive: a campaign
killed with SIGKILL (or any way that runs no clean-up) would leave them all running, holding its
stdout. So:

* every worker watches the campaign's process (:func:`watch`: a thread blocked on a Linux pidfd,
  else polling every half second) and kills itself as soon as that process is gone;
* the fork server, while it loads or compiles the engine (before it forks any worker), and the
  compile helpers it starts, die with their parent (:func:`die_with_parent`, Linux's
  ``PR_SET_PDEATHSIG``), armed by :func:`arm_helper` from their first line: this module imports
  nothing but the standard library, and the packages above it import their modules when first
  used, so importing it costs milliseconds even while the engine is not compiled yet (a helper
  killed before it was armed would live on for a cold compile, a minute, holding the pipes);
* the fork server and the resource tracker then exit on their own: they stop when every process
  holding their pipes (the campaign and its workers) has gone.

``python -m forage.campaign.lifeline MODULE ARG...`` runs ``MODULE`` as ``__main__`` armed so (the
compile helpers of :mod:`forage.campaign.warmup`).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import runpy
import select
import signal
import sys
import threading
import time

_PR_SET_PDEATHSIG = 1
PARENT_VARIABLE = "FORAGE_HELPER_PARENT"  # the pid of the process that starts a helper
POLL_INTERVAL_S = 0.5  # without pidfds, how often a worker checks that the campaign is alive


def die_with_parent(enabled: bool = True) -> bool:
    """Have this process killed (SIGKILL) when its parent exits (``enabled``), or no longer.

    Linux only (``prctl(PR_SET_PDEATHSIG)``); returns whether it took effect. Linux ties the
    signal to the parent *thread* that started this process: use it for processes started from a
    thread that outlives them (the main thread) or only for a while (the fork server's warm-up).
    """
    if not sys.platform.startswith("linux"):
        return False
    libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
    return bool(libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL if enabled else 0, 0, 0, 0) == 0)


def helper_environment() -> dict[str, str]:
    """The environment to start a helper with: this one, naming this process as its parent
    (:data:`PARENT_VARIABLE`) for :func:`arm_helper` to check."""
    return {**os.environ, PARENT_VARIABLE: str(os.getpid())}


def arm_helper() -> bool:
    """Make this helper process die with its parent (:func:`die_with_parent`) and ignore Ctrl-C:
    a Ctrl-C reaches the whole process group, and the campaign alone answers it (its helpers then
    die with it, without a ``KeyboardInterrupt`` traceback of their own). A parent that died
    before the lifeline was armed (this process then has another parent than the one
    :func:`helper_environment` named) kills this process at once. Returns whether the lifeline
    took effect (Linux)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    armed = die_with_parent()
    parent = os.environ.get(PARENT_VARIABLE)
    if armed and parent and parent != str(os.getppid()):
        _kill_self()
    return armed


def _kill_self() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def _wait_for_exit(pid: int) -> None:
    """Return once process ``pid`` has exited (at once if it has already)."""
    try:
        handle = os.pidfd_open(pid)
    except ProcessLookupError:
        return
    except (AttributeError, OSError):  # no pidfds (not Linux >= 5.3): poll
        while True:
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                return
            except PermissionError:  # alive, under another user
                pass
            time.sleep(POLL_INTERVAL_S)
    poller = select.poll()
    poller.register(handle, select.POLLIN)
    while not poller.poll():
        pass


def watch(pid: int) -> threading.Thread:
    """Kill this process (SIGKILL: nothing of a run in progress is kept) as soon as process ``pid``
    exits, from a daemon thread. Returns the thread."""

    def wait_then_die() -> None:
        _wait_for_exit(pid)
        _kill_self()

    thread = threading.Thread(target=wait_then_die, name=f"forage-watch-{pid}", daemon=True)
    thread.start()
    return thread


if __name__ == "__main__":
    arm_helper()
    sys.argv = sys.argv[1:]  # MODULE ARG...: the module sees its own arguments
    runpy.run_module(sys.argv[0], run_name="__main__", alter_sys=True)
