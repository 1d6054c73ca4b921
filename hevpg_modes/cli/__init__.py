"""Command-line interface ``hevpg``.

Each sub-command lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (a callable
taking the parsed namespace and returning an exit code).  Tables go to
stdout, ``--json`` prints only JSON on stdout, progress and logs go to stderr.
Errors raised on purpose (:class:`hevpg_modes.errors.HevpgError`) and
operating-system errors become one line on stderr and exit code 2, never a
traceback (docs/errors.md).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings

from hevpg_modes import __version__
from hevpg_modes.cli.common import check_list_options, merge_topology_argument, size_limits_from_args
from hevpg_modes.errors import HevpgError, HevpgWarning

__all__ = ["main", "build_parser", "SUBCOMMAND_MODULES"]

#: Sub-command modules (``<name>_cmd``), in the order they appear in ``hevpg --help``.
SUBCOMMAND_MODULES = ["modes", "draw", "enumerate", "cycles", "maps", "dp", "nlp", "compare", "simulate", "screen",
                      "performance", "report", "merge_parts"]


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
    parser.add_argument("--version", action="version", version=f"hevpg_modes {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(f"{__name__}.{name}_cmd").register(subparsers)
    return parser


def _show_warning(command: str):
    """A ``warnings.showwarning`` that prints HevpgWarnings as one ``hevpg CMD: warning:`` line."""
    default = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, HevpgWarning):
            print(f"hevpg {command}: warning: {message}", file=sys.stderr, flush=True)
        else:
            default(message, category, filename, lineno, file, line)

    return show


def _error_text(exc: BaseException) -> str:
    """One line for a user-caused error: the class of a HevpgError, the file of an OSError."""
    if isinstance(exc, HevpgError):
        return f"{type(exc).__name__}: {exc}"
    if isinstance(exc, UnicodeDecodeError):
        return f"a file is not UTF-8 text ({exc.reason} at byte {exc.start}); save it as UTF-8"
    if isinstance(exc, OSError) and exc.filename is not None:
        return f"{exc.strerror or type(exc).__name__}: {exc.filename!s}"
    return str(exc) or type(exc).__name__


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``hevpg`` console script.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit code: 0 on success; 2 for a usage error, a
        :class:`~hevpg_modes.errors.HevpgError` or an operating-system error
        (missing file, permission, not UTF-8); 130 when interrupted.  Any
        other exception is a bug and keeps its traceback.
    """
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    repeated = repeated_options(parser, argv)
    if repeated:
        print(f"hevpg {args.command}: error: OptionError: {repeated}", file=sys.stderr, flush=True)
        return 2
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning(args.command)
        warnings.simplefilter("always", HevpgWarning)
        try:
            merge_topology_argument(args)
            check_list_options(args)
            with size_limits_from_args(args):
                return int(args.func(args) or 0)
        except (HevpgError, OSError, UnicodeDecodeError) as exc:
            if isinstance(exc, BrokenPipeError):
                return _quiet_broken_pipe()
            print(f"hevpg {args.command}: error: {_error_text(exc)}", file=sys.stderr, flush=True)
            return 2
        except KeyboardInterrupt as exc:
            # A command that kept partial work says so in the exception's text.
            print(f"hevpg {args.command}: interrupted{': ' + str(exc) if str(exc) else ''}", file=sys.stderr, flush=True)
            return 130


def repeated_options(parser: argparse.ArgumentParser, argv: list[str]) -> str | None:
    """Why the command line gives a single-valued option twice, or None.

    argparse keeps the last of ``--cycle a --cycle b`` without a word; a
    repeated option that takes one value is refused instead (options that
    collect a list, such as ``hevpg screen --cycle``, may repeat).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The ``hevpg`` parser.
    argv : list of str
        The arguments, without the program name.

    Returns
    -------
    str or None
    """
    sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
    command = next((a for a in argv if not a.startswith("-")), None)
    if sub is None or command not in sub.choices:
        return None
    single = {}
    for action in sub.choices[command]._actions:
        if isinstance(action, (argparse._AppendAction, argparse._CountAction, argparse._HelpAction)):
            continue
        for flag in action.option_strings:
            single[flag] = action
    seen: dict[argparse.Action, list[str]] = {}
    for arg in argv[argv.index(command) + 1:]:
        if arg == "--":
            break
        flag = arg.split("=", 1)[0]
        if flag in single:
            seen.setdefault(single[flag], []).append(flag)
    for flags in seen.values():
        if len(flags) > 1:
            spelled = " and ".join(sorted(set(flags))) if len(set(flags)) > 1 else flags[0]
            return f"{spelled} given {len(flags)} times; it takes one value: give it once"
    return None


def _quiet_broken_pipe() -> int:
    """Output piped into e.g. ``head``: stop quietly, as Unix tools do."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
