"""The rich tables several commands print: messages seen, with their counters."""

from __future__ import annotations

from rich.console import Console
from rich.table import Table

from twr.link.catalog import CATALOG


def message_table(title: str, stats: dict, columns: dict | None = None) -> Table:
    """One row per message seen, in catalog order (rows never move): name, the ``columns``
    (header -> f(name) -> text), frames and frames lost, from counters with the
    ``twr decode --json`` keys."""
    columns = columns or {}
    t = Table(title=title)
    t.add_column("message")
    for header in (*columns, "frames", "lost"):
        t.add_column(header, justify="right")
    order = sorted(stats["by_message"].items(),
                   key=lambda kv: (CATALOG[kv[0]].msg_id if kv[0] in CATALOG else 256, kv[0]))
    for name, n in order:
        t.add_row(name, *(f(name) for f in columns.values()), str(n),
                  str(stats["lost_by_message"].get(name, 0)))
    return t


def print_stats(stats: dict, title: str, console: Console | None = None) -> None:
    console = console or Console()
    console.print(message_table(f"{title} — {stats['dialect']} dialect", stats,
                                {"id": lambda name: f"0x{CATALOG[name].msg_id:02x}"}))
    console.print(
        "frames {frames}   crc_errors {crc_errors}   framing_errors {framing_errors}   "
        "oversize {oversize}   unknown_ids {unknown_ids}   lost {lost}   duplicates {duplicates}   "
        "reorders {reorders}".format(**stats), highlight=False)
