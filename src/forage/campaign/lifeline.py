"""Helper processes that die with the campaign that started them.

A campaign's local workers are forked by the fork server, not by the campaign's own process, and
each holds pipes that keep the fork server, the resource tracker and itself alive: a campaign
killed with SIGKILL (or any way that runs no clean-up) would leave them all running, holding its
stdout. So:

* every worker watches the campaign's process (:func:`watch`: a thread blocked on a Linux pidfd,
  else polling every half second) and kills itself as soon as that process is gone;
* the fork server, while it loads or compiles the engine (before it forks any worker), and the
  compile helpers it starts, die with their parent (:func:`die_with_parent`, Linux's
  ``PR_SET_PDEATHSIG``);
* the fork server and the resource tracker then exit on their own: they stop when every process
  holding their pipes (the campaign and its workers) has gone.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import select
import signal
import sys
import threading
import time

_PR_SET_PDEATHSIG = 1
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
