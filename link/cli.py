"""The ``twr`` console command.  Each package contributes its subcommands.

A subcommand module exposes ``register(subparsers)``, which adds its parsers and
sets ``func`` on each; ``func(args)`` returns the exit status.  Errors a user can
fix are raised as :class:`UserError` and printed as one line on stderr.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .errors import UserError

# in the order they appear in `twr --help`
COMMAND_MODULES = (
    "link.commands",
    "link.logcmd",
    "link.portcmds",
    "sim_devices.cli",
    "calibrate.cli",
    "identify.cli",
)


def _version() -> str:
    from importlib import metadata

    try:
        return f"{metadata.version('twr-toolkit')} (protocol {_protocol()})"
    except metadata.PackageNotFoundError:
        return f"(not installed) (protocol {_protocol()})"


def _protocol() -> int:
    from .catalog import PROTOCOL_VERSION

    return PROTOCOL_VERSION


class _Parser(argparse.ArgumentParser):
    """Usage mistakes are one line too (argparse prints the whole usage first)."""

    def error(self, message: str):
        print(f"{self.prog}: error: {message} (see `{self.prog} --help`)", file=sys.stderr)
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="twr",
        description="PC-side toolkit for two-wheeled robots: telemetry link, IMU calibration, "
                    "motor identification and virtual devices.",
    )
    parser.add_argument("--version", action="version", version=f"twr {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            continue
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help, --version, a usage error: a status, in process too
        return int(e.code or 0)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"twr {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"twr {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
