"""The report: every experiment's table, figures and disagreements in one Markdown page and
its self-contained HTML, published with the logs and the figures' data as one folder."""

from __future__ import annotations

import json
import time
from pathlib import Path

from twr.common.files import atomic_write, building_dir

from .experiments import (
    DURATIONS,
    TWMR_CASES,
    Experiment,
    balance_experiment,
    slope_experiment,
    twmr_experiment,
)


def _text(text) -> str:
    """Markdown of plain text: _ (x_d, τ_M) is not emphasis, except inside `code`."""
    parts = str(text).split("`")
    return "`".join(p if i % 2 else p.replace("_", "\\_") for i, p in enumerate(parts))


def _cell(text) -> str:
    """A table cell: a | inside it (|pitch|) would end the cell."""
    return _text(text).replace("|", "\\|")


def report_markdown(exps: list[Experiment], quick: bool, seed: int, seconds_wall: float) -> str:
    lines = ["# The thesis on the virtual robots", "",
             f"`twr reproduce thesis{' --quick' if quick else ''} --seed {seed}`: every experiment below ran "
             "on twr's virtual devices (firmware, sensors and physics of `twr sim`) in "
             f"{seconds_wall:.0f} s; "
             "each number was measured from the telemetry the device streamed, logged beside this report "
             "as MCAP.", ""]
    dis = [d for e in exps for d in e.disagreements]
    lines += ["## Where the virtual robots disagree with the thesis", ""]
    lines += ([f"* {_text(d)}" for d in dis] if dis
              else ["Nowhere: every number agrees with the thesis's statement."])
    lines.append("")
    for e in exps:
        lines += [f"## {e.title} (thesis Figs {e.figures})", "", f"Setup: {_text(e.setup)}.", "",
                  "| measured | virtual robot's firmware, or the thesis's equations where the row says so | thesis "
                  "| verdict |", "|---|---|---|---|",
                  *["| " + " | ".join(_cell(c) for c in row) + " |" for row in e.table], ""]
        lines += [f"![{name}]({name})" for name in e.pngs] + [""]
    lines += ["## Files", "", ("* `<experiment>.mcap`: everything each virtual device streamed "
                               "(open in Foxglove, or `twr export FILE --csv DIR`)"),
              "* `<figure>.csv`: the data of each figure; `reproduce.json`: the numbers", ""]
    return "\n".join(lines)


def reproduce(out: Path, quick: bool = False, seed: int = 1, say=lambda msg: None) -> dict:
    """Run every experiment and publish the report folder ``out`` as a whole."""
    from twr.common.reporting import html_from_markdown

    pick = 1 if quick else 0
    start = time.monotonic()
    with building_dir(out) as work:
        exps = [twmr_experiment(traj, DURATIONS[traj][pick], seed, work, say) for traj in TWMR_CASES]
        exps.append(balance_experiment(DURATIONS["balance"][pick], seed, work, say))
        exps.append(slope_experiment(DURATIONS["slope"][pick], seed, work, say))
        figures = {k: v for e in exps for k, v in e.pngs.items()}
        md = report_markdown(exps, quick, seed, time.monotonic() - start)
        numbers = {"quick": quick, "seed": seed, "experiments": {e.key: e.numbers for e in exps},
                   "disagreements": [d for e in exps for d in e.disagreements]}
        files = {"report.md": md.encode(),
                 "report.html": html_from_markdown(md, figures, "twr reproduce thesis").encode(),
                 "reproduce.json": json.dumps(numbers, indent=1).encode(), **figures,
                 **{k: v for e in exps for k, v in e.csvs.items()}}
        for name, data in files.items():
            atomic_write(work / name, data)
    return numbers
