"""The ``forage`` command line: a thin shell over the library.

Every command lives in a module of this package with a ``register(subparsers)`` function that adds
its parser and sets ``handler``. A user's mistake (a bad value, a missing or malformed file) prints
one line ``error: ...`` on stderr and exits with status 2; nothing computed before it is lost.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from ..errors import ForageError

COMMAND_MODULES = ("run", "campaign", "view", "paper", "study")


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one ``error: ...`` line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(
            2,
            f"error: {self.prog.split(' ', 1)[-1]}: {message}\n"
            if " " in self.prog
            else f"error: {message}\n",
        )


def build_parser() -> Parser:
    parser = Parser(
        prog="forage",
        description="Simulate multi-robot central place foraging (MMDF, DDSA, CPFA and any installed "
        "algorithm) and reproduce the paper.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"forage {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    commands.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(f"{__name__}.{name}").register(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except ForageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into a command that stopped reading (e.g. head)
        sys.stderr.close()
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
