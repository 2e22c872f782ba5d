"""The benchmark's tables as Markdown and CSV: one table per (scenario, setting) group, one row per method.

Tables II and IV (:mod:`solonav.eval.benchmark`, :mod:`solonav.eval.table4`) differ only in their columns, their
group headings and whether published rows stand beside ours; :func:`write_grouped_tables` writes either.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from solonav.utils.io import atomic_write_text

CI_METRICS = ("success", "collision")  # the rates whose 95 % interval (row[f"{name}_ci"]) is printed and saved


@dataclass(frozen=True)
class Column:
    """One metric column: the row's ``key``, its ``heading``, the decimals it is printed with (``published_digits``
    for a published figure); a rate of :data:`CI_METRICS` is printed with its interval."""

    key: str
    heading: str
    digits: int = 3
    published_digits: int | None = None

    @property
    def interval(self) -> str | None:
        name = self.key.removesuffix("_rate")
        return f"{name}_ci" if name in CI_METRICS else None

    def cell(self, row: dict) -> str:
        text = fmt(row.get(self.key), self.digits)
        if self.interval is not None:
            low, high = row[self.interval]
            text += f" [{low:.3f}, {high:.3f}]"
        return text


def fmt(value: float | None, digits: int = 3) -> str:
    """``value`` with ``digits`` decimals, ``-`` for a figure that does not exist (None)."""
    return "-" if value is None else f"{value:.{digits}f}"


Published = Callable[[str, str], list[tuple[str, str, dict]]]
"""(scenario, setting) -> the published rows of that group: (method label, source, figures by column key)."""


def write_grouped_tables(rows: Sequence[dict], out: Path, name: str, preamble: str, columns: Sequence[Column],
                         group_heading: Callable[[str, str, dict], str], published: Published | None = None,
                         ) -> tuple[Path, Path]:
    """``out/NAME.md`` (``preamble``, then one table per (scenario, setting) of ``rows``, in the order of their
    first row, headed by ``group_heading(scenario, setting, first row)``) and ``out/NAME.csv`` (every row, the
    intervals last); with ``published``, a "source" column and the published rows of each group after ours."""
    md = io.StringIO()
    md.write(preamble)
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    source = ["source"] if published else []
    writer.writerow(["scenario", "setting", "method", *source, "episodes", *[c.key for c in columns],
                     *[f"{m}_ci_{end}" for m in CI_METRICS for end in ("low", "high")]])
    for scenario, setting in dict.fromkeys((r["scenario"], r["setting"]) for r in rows):
        group = [r for r in rows if (r["scenario"], r["setting"]) == (scenario, setting)]
        md.write(f"\n## {group_heading(scenario, setting, group[0])}\n\n")
        md.write("| method | " + "source | " * bool(published) + " | ".join(c.heading for c in columns) + " |\n")
        md.write("|---|" + "---|" * (len(columns) + bool(published)) + "\n")
        for r in group:
            md.write(f"| {r['label']} | " + "ours | " * bool(published) + " | ".join(c.cell(r) for c in columns)
                     + " |\n")
            writer.writerow([scenario, setting, r["label"], *(["ours"] if published else []), r["episodes"],
                             *[r[c.key] for c in columns], *[x for m in CI_METRICS for x in r[f"{m}_ci"]]])
        for label, origin, figures in published(scenario, setting) if published else ():
            cells = [fmt(figures.get(c.key), c.published_digits or c.digits) for c in columns]
            md.write(f"| {label} | {origin} | " + " | ".join(cells) + " |\n")
            writer.writerow([scenario, setting, label, origin, 500 if origin == "CrowdNav" else "",
                             *[figures.get(c.key, "") for c in columns], *[""] * 2 * len(CI_METRICS)])
    md_path, csv_path = out / f"{name}.md", out / f"{name}.csv"
    atomic_write_text(md_path, md.getvalue())
    atomic_write_text(csv_path, buffer.getvalue())
    return md_path, csv_path


__all__ = ["CI_METRICS", "Column", "fmt", "write_grouped_tables"]
