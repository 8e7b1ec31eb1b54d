"""The ``fvvgraph`` command: argument parsing and error reporting, no logic of its own.

Each subcommand lives in ``fvvgraph/cli/<name>.py`` and provides ``register(subparsers)``,
which adds its parser and sets ``run=<function(args) -> int>``. Exit status: 0 success, 2 bad
input or usage (one line naming the file, the field and what was expected), 1 internal error,
3 a failed ``fvvgraph quality --require``.
"""

from __future__ import annotations

import argparse
import atexit
import importlib
import logging
import os
import sys
import threading
import traceback
from collections.abc import Sequence
from typing import NoReturn

from fvvgraph.errors import (
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_OK,
    EXIT_REQUIREMENT,
    FvvGraphError,
    GLUnavailableError,
    InputError,
)

__all__ = ["main", "run"]

#: Subcommands in the order ``--help`` lists them (the data flow's order).
COMMANDS = (
    "demo",
    "pose2d",
    "triangulate",
    "segment",
    "detect",
    "build",
    "walk",
    "play",
    "quality",
    "plan",
    "onset",
    "budget",
    "export",
    "evaluate",
    "samples",
)


def build_parser(commands: Sequence[str] = COMMANDS) -> argparse.ArgumentParser:
    """The parser of ``commands`` (default: all of them, for ``--help``)."""
    from fvvgraph import __version__

    parser = argparse.ArgumentParser(
        prog="fvvgraph",
        description="Motion graphs for free-viewpoint video, from skeletons, before "
        "reconstruction.",
        epilog=f"exit status: {EXIT_OK} done, {EXIT_INTERNAL} internal error, {EXIT_BAD_INPUT} "
        f"bad input (the message names the file and field), {EXIT_REQUIREMENT} a --require "
        "gate failed",
    )
    parser.add_argument("--version", action="version", version=f"fvvgraph {__version__}")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="log more (-v: info, -vv: debug)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in commands:
        importlib.import_module(f"fvvgraph.cli.{name}").register(sub)
    return parser


#: What to install for a Python package a command imports that is missing: the distribution
#: that provides it (fvvgraph depends on all of them but Dask's, which its 'scale' extra names).
_PROVIDERS = {"pxr": "usd-core", "imageio_ffmpeg": "imageio-ffmpeg",
              "moderngl_window": "moderngl-window", "dask": "fvvgraph[scale]",
              "distributed": "fvvgraph[scale]"}


def _missing_package(exc: ModuleNotFoundError) -> str | None:
    """The message for a third-party package the command needs that is not installed (None
    for anything else: a module of fvvgraph's own that is missing is an internal error)."""
    top = (exc.name or "").split(".")[0]
    if not top or top == "fvvgraph":
        return None
    return (f"this command needs the Python package '{top}', which is not installed here: "
            f"pip install '{_PROVIDERS.get(top, top)}'")


def _requested(argv: Sequence[str]) -> str | None:
    """The command named by ``argv`` (its first word that is not an option), if it is one."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in COMMANDS else None
        if word in ("-h", "--help"):
            return None
    return None


def main(argv: Sequence[str] | None = None) -> int:
    words = list(sys.argv[1:] if argv is None else argv)
    # Only the command asked for is set up: registering every command imports what each one's
    # help text names (networkx, the pose models' adapters, ...), more than a short run needs.
    named = _requested(words)
    parser = build_parser(COMMANDS if named is None else (named,))
    args = parser.parse_args(words)
    level = [logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)]
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.run(args) or EXIT_OK)
    except GLUnavailableError as exc:
        print(f"fvvgraph {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (InputError, FvvGraphError) as exc:
        print(f"fvvgraph {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"fvvgraph {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # an internal error: say so and keep the traceback for the report
        missing = _missing_package(exc) if isinstance(exc, ModuleNotFoundError) else None
        if missing is not None:
            print(f"fvvgraph {args.command}: error: {missing}", file=sys.stderr)
            return EXIT_BAD_INPUT
        traceback.print_exc()
        print(
            f"fvvgraph {args.command}: internal error (please report it with the traceback above)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


def run() -> NoReturn:
    """The ``fvvgraph`` program (its console script and ``python -m fvvgraph``): :func:`main`
    on the command line, then the process ends with its status.

    Everything a command makes is written and closed when :func:`main` returns; what is left is
    the interpreter's own teardown, which frees every module's objects one by one: a visible
    share of a short command's run, spent on memory the process returns anyway. So
    when no other thread that the interpreter would wait for is running, the exit handlers run
    (logging's among them), the standard streams are flushed and the process exits at once;
    otherwise, or if flushing fails (a closed pipe), it exits as usual.
    """
    code = main()
    waited_for = [t for t in threading.enumerate()
                  if t is not threading.main_thread() and t.is_alive() and not t.daemon]
    if not waited_for:
        atexit._run_exitfuncs()
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        except (OSError, ValueError):
            sys.exit(code)
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    run()
