"""Long tables of the session report: a short summary on the page, the whole table in a CSV appendix.

A table of hundreds of rows (every rejected candidate of a cluttered session, every input file's SHA-256) is
what a printed report must not carry whole. :func:`long_table_html` shows, on screen and on paper, the counts
per reason (when the table has one) and the first rows, with a link to the whole table written as a CSV file
next to the report (``APPENDICES``); on screen the whole table is also in a collapsed ``<details
class="appendix">``, which the print style sheet leaves out (``boresight.reports.html.STYLE``). A table no
longer than ``first`` rows is shown whole, on screen and on paper, and gets no appendix.
"""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

from .html import escape, plural, table

__all__ = ["APPENDICES", "FIRST_ROWS", "reason_kind", "write_csv", "reason_counts_html", "long_table_html"]

#: the CSV files the session report may write next to report.html (moved with it; stale ones removed)
APPENDICES = ("rejected-candidates.csv", "rejections.csv", "acquisitions.csv", "files.csv")
#: rows of a long table shown on the page
FIRST_ROWS = 10


def reason_kind(reason: str) -> str:
    """A reason without its numbers, for counting: parenthesised details dropped, every number written ``#``
    ("edge blur 8.0 px > 5 px: a soft blob (coarse fit)" -> "edge blur # px > # px: a soft blob")."""
    text = re.sub(r"\s*\([^()]*\)", "", reason or "")
    text = re.sub(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?", "#", text)
    return " ".join(text.split()) or "(no reason given)"


def write_csv(path, header: list[str], records: list[list]) -> Path:
    """``records`` (plain values) under ``header`` as a UTF-8 CSV file at ``path``."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(records)
    path = Path(path)
    path.write_text(buf.getvalue(), encoding="utf-8")
    return path


def reason_counts_html(table_id: str, reasons: list[str], caption: str) -> str:
    """A table of how many rows have each kind of reason (:func:`reason_kind`), most frequent first (ties in
    alphabetical order)."""
    counts: dict[str, int] = {}
    for r in map(reason_kind, reasons):
        counts[r] = counts.get(r, 0) + 1
    rows = [[("count", str(n)), ("reason", escape(r))]
            for r, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))]
    return table(table_id, ["count", "reason"], rows, caption)


def long_table_html(table_id: str, header: list[str], rows: list[list[tuple]], caption: str, *,
                    records: list[list], csv_name: str, appendix_dir=None, reasons: list[str] | None = None,
                    what: tuple[str, str] = ("row", "rows"), first: int = FIRST_ROWS) -> str:
    """The table ``table_id`` (cells as :func:`boresight.reports.html.table`'s ``rows``) as the page shows it.

    Up to ``first`` rows: the table itself. Longer: the counts per reason (``reasons``, one per row; table
    ``<table_id>-counts``), the first ``first`` rows (table ``<table_id>-first``), a link to ``csv_name``
    (written into ``appendix_dir`` from ``records``, the rows' plain values under ``header``; no link without
    ``appendix_dir``) and the whole table collapsed in ``<details class="appendix">`` (not printed).
    ``what``: the singular and plural of a row's noun, for the sentences."""
    if len(rows) <= first:
        return table(table_id, header, rows, caption)
    noun = plural(len(rows), *what)
    parts = []
    if reasons is not None:
        parts.append(reason_counts_html(f"{table_id}-counts", reasons, "By reason"))
    link = ""
    if appendix_dir is not None:
        write_csv(Path(appendix_dir) / csv_name, header, records)
        link = (f' The whole table is the CSV appendix <a class="appendix-link" href="{escape(csv_name)}">'
                f"{escape(csv_name)}</a> next to this report.")
    counted = ("how many of each reason (reasons that differ only in their numbers counted together, the numbers "
               "shown as #), then " if reasons is not None else "")
    parts.insert(0, f'<p class="note" id="{table_id}-summary">{noun}: {counted}the first {first} below.{link}</p>')
    parts.append(table(f"{table_id}-first", header, rows[:first], caption))   # "the first N" said above
    parts.append(f'<details class="appendix" id="{table_id}-details"><summary>All {noun} (on screen only; '
                 f"printed: the CSV appendix)</summary>" + table(table_id, header, rows, caption) + "</details>")
    return "\n".join(parts)
