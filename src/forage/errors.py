"""The one exception family of forage.

Every error caused by a user's input (a bad parameter, a missing or malformed file, a damaged result
folder) is a :class:`ForageError`; the command line prints its message as one ``error: ...`` line and
exits with status 2. Anything else is a bug and keeps its traceback.
"""

from __future__ import annotations


class ForageError(Exception):
    """Base class of every error forage reports to its user."""


class ConfigError(ForageError, ValueError):
    """A scenario, campaign or command-line value is invalid."""


class LayoutError(ForageError, ValueError):
    """A target layout cannot be generated or read."""


class ResultError(ForageError):
    """A result folder is missing, incomplete or damaged."""


class ExecutionError(ForageError):
    """Runs could not be executed: a worker process died, a Dask cluster is unreachable, has no
    workers or was lost. What was stored stays; running the command again resumes."""
