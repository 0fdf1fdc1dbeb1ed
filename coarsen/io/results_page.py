"""A results file of the documentation (``docs/results/*.md``), written whole by the script
that measures it.

A results file is what a docs page includes under its prose: a header that says how to
regenerate it and under what conditions it was measured, then tables made from the numbers
the script measured in that run. Nothing in it is typed by hand, so it cannot go stale
without the regenerate command saying so.

    page = ResultsPage("python analysis/benchmarks/bench_x.py --reps 3")   # starts the clock
    ...measure...
    page.table(["alpha", "wall s"], [[0, f"{w:.2f}"]])
    page.write("docs/results/x.md")

The header reads "**Regenerate:** `COMMAND` (this script writes this file)" and then
"Measured DATE, N cores, load average A before and B after, C CPU-s in this process and its
children" (the load average is the machine's one-minute average: on a shared machine it says
how far wall times can be trusted). ``note`` lines go under the header, before the tables.
"""

from __future__ import annotations

import os
import resource
import time
from pathlib import Path


def _cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def markdown_table(headers: list[str], rows: list[list]) -> str:
    """A markdown table; every cell is ``str()`` of its value (format numbers before)."""
    if any(len(r) != len(headers) for r in rows):
        raise ValueError(f"a row has not {len(headers)} cells: {rows}")
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


class ResultsPage:
    """The results file being measured: created when the measurement starts (it records the
    date, the load average and the CPU clock then), filled with tables and paragraphs of
    generated text, written at the end (``write``: the header with the conditions at that
    moment, then the parts in the order they were added)."""

    def __init__(self, command: str):
        self.command = command
        self.date = time.strftime("%Y-%m-%d")
        self.load_before = os.getloadavg()[0]
        self.cpu_before = _cpu_seconds()
        self.notes: list[str] = []
        self.parts: list[str] = []

    def note(self, text: str) -> None:
        """A line of conditions under the header (set-up, seeds, what a column means)."""
        self.notes.append(text)

    def heading(self, text: str) -> None:
        """A bold caption before the next table."""
        self.parts.append(f"**{text}**\n")

    def text(self, text: str) -> None:
        """A generated paragraph (numbers formatted from the measurement, not typed)."""
        self.parts.append(text.rstrip() + "\n")

    def table(self, headers: list[str], rows: list[list]) -> None:
        self.parts.append(markdown_table(headers, rows))

    def render(self) -> str:
        cpu = _cpu_seconds() - self.cpu_before
        cond = (f"Measured {self.date}, {os.cpu_count()} cores, load average "
                f"{self.load_before:.2f} before and {os.getloadavg()[0]:.2f} after, "
                f"{cpu:.0f} CPU-s in this process and its children.")
        head = [f"**Regenerate:** `{self.command}` (this script writes this file)", "",
                " ".join([cond] + self.notes), ""]
        return "\n".join(head) + "\n" + "\n".join(self.parts)

    def write(self, path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.render())
        return path
