"""Entry point of the ``granfab`` command.

Each subcommand family lives in its own module with a ``register(subparsers)`` function that
adds its parser and sets ``func`` (a callable taking the parsed arguments and returning an exit
status). Errors are turned into exit statuses here, once: 2 for bad input, 3 for a
numerical failure, 1 for anything else; one line on standard error, the traceback only with
``--debug`` (accepted anywhere on the line). A reader that closes standard output early
(``granfab laws | head -1``) ends the command quietly with status 0.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import threading
import traceback

from granfab import __version__
from granfab.errors import InputError, UnstableError

# Subcommand modules, in the order they appear in --help.
SUBCOMMAND_MODULES = (
    "granfab.cli.demo",
    "granfab.cli.dem",
    "granfab.cli.laws",
    "granfab.cli.drive",
    "granfab.cli.compare",
    "granfab.cli.charts",
    "granfab.cli.ensemble",
    "granfab.cli.select",
)


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as InputError (exit 2, one line)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise InputError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="granfab",
        description="Microstatistics of 2D granular packings turned into constitutive models.",
    )
    parser.add_argument("--version", action="version", version=f"granfab {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in SUBCOMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue  # that family is not built yet
            raise
        module.register(sub)
    return parser


def _terminate(signum, frame):
    raise KeyboardInterrupt  # SIGTERM ends a command like Ctrl-C: files closed "interrupted"


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    # --debug is accepted anywhere on the line (before or after the subcommand)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    on_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if on_main else None
    try:
        status = _main(argv, debug)
        sys.stdout.flush()  # a closed pipe shows here, inside the handler below
        return status
    except BrokenPipeError:
        # the reader stopped reading (granfab laws | head -1): not an error of granfab
        _silence_stdout()
        return 0
    finally:
        if on_main and previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _silence_stdout() -> None:
    """Point standard output at /dev/null so the interpreter's last flush cannot fail."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, sys.stdout.fileno())
    finally:
        os.close(devnull)


def _main(argv: list[str], debug: bool) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 2
        return int(args.func(args) or 0)
    except InputError as exc:
        if debug:
            traceback.print_exc()
        print(f"granfab: error: {exc}", file=sys.stderr)
        return 2
    except UnstableError as exc:
        if debug:
            traceback.print_exc()
        print(f"granfab: numerical failure: {exc}", file=sys.stderr)
        return 3
    except BrokenPipeError:
        raise  # handled by main: the reader closed standard output
    except KeyboardInterrupt as exc:  # a run's Interrupted says where and how to resume
        print(f"granfab: interrupted: {exc}" if str(exc) else "granfab: interrupted",
              file=sys.stderr)
        return 130
    except Exception as exc:  # anything else is a bug or an environment problem
        if debug:
            traceback.print_exc()
        else:
            print(
                f"granfab: unexpected {type(exc).__name__}: {exc} (rerun with --debug)",
                file=sys.stderr,
            )
        return 1


if __name__ == "__main__":
    sys.exit(main())
