"""The ``forcenet`` command line.

Each command lives in its own module ``forcenet.cli.<name>`` exposing
``register(subparsers)``; ``analyze`` sub-commands live in
``forcenet.cli.analyze_<what>`` exposing ``register_analyze(subparsers)``.
Errors from forcenet become one line on stderr and exit status 2; ``--debug``
shows the traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from forcenet.errors import ForcenetError

# Commands, in the order ``forcenet --help`` lists them.
COMMANDS: list[str] = [
    "info",
    "export",
    "convert",
    "report",
    "reproduce",
    "simulate",
    "ensemble",
    "study",
]
# Sub-commands of ``forcenet analyze``.
ANALYSES: list[str] = [
    "growth",
    "attachment",
    "tails",
    "fabric",
    "network",
]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own usage errors: one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    from forcenet._version import __version__

    parser = _Parser(
        prog="forcenet", description="Granular contact-force networks as weighted dynamic networks."
    )
    parser.add_argument("--version", action="version", version=f"forcenet {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"forcenet.cli.{name}").register(sub)
    if ANALYSES:
        p = sub.add_parser("analyze", help="run one analysis on a trajectory")
        asub = p.add_subparsers(dest="analysis", metavar="ANALYSIS", parser_class=_Parser)
        asub.required = True
        for name in ANALYSES:
            importlib.import_module(f"forcenet.cli.analyze_{name}").register_analyze(asub)
    return parser


def main(argv=None) -> int:
    for stream in (sys.stdout, sys.stderr):
        # file names with undecodable bytes print as \xNN instead of a codec error
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ForcenetError, OSError, ValueError) as exc:
        if args.debug:
            raise
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"forcenet: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("forcenet: interrupted", file=sys.stderr)
        return 130
