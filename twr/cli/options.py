"""Options several commands share, said once."""

from __future__ import annotations

BAUD = 115200


def add_baud(parser) -> None:
    """``--baud``: the serial port's rate (a virtual ``sim:`` port ignores it)."""
    parser.add_argument("--baud", type=int, default=BAUD, help=f"serial baud rate [bit/s] (default {BAUD})")
