"""Command-line interface ``hevpg``.

Each sub-command lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (a callable
taking the parsed namespace and returning an exit code).  Tables go to
stdout, ``--json`` prints only JSON on stdout, progress and logs go to stderr.
Errors raised on purpose (:class:`hevpg_modes.errors.HevpgError`) become one
line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ..errors import HevpgError

__all__ = ["main", "build_parser", "SUBCOMMAND_MODULES"]

#: Sub-command modules (``<name>_cmd``), in the order they appear in ``hevpg --help``.
SUBCOMMAND_MODULES = ["modes", "enumerate", "cycles", "maps", "dp", "compare", "simulate"]


def build_parser() -> argparse.ArgumentParser:
    """Build the ``hevpg`` argument parser with every sub-command.

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = argparse.ArgumentParser(
        prog="hevpg",
        description="Planetary-gear hybrid powertrains: modes, enumeration, "
        "minimum-fuel control and forward simulation.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(f"{__name__}.{name}_cmd").register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``hevpg`` console script.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit code: 0 on success, 2 for a usage error or a :class:`~hevpg_modes.errors.HevpgError`.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args) or 0)
    except HevpgError as exc:
        print(f"hevpg {args.command}: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    except (FileNotFoundError, KeyboardInterrupt) as exc:
        print(f"hevpg {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # Output piped into e.g. `head`: stop quietly, as Unix tools do.
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
