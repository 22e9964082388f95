"""HTML building blocks of the reports: escaping, number formatting, tables with ids, the shared style.

Tables are plain HTML with an ``id`` and one ``<td class=KEY>`` per cell so that a test or a script can
find a value; numbers are printed at the precision the caller asks for and empty when not finite.
"""

from __future__ import annotations

import base64
import html
import io

import numpy as np

__all__ = ["STYLE", "escape", "fmt", "table", "figure_png_base64"]


def escape(x) -> str:
    """HTML-escaped text of ``x`` (``None`` -> empty)."""
    return html.escape("" if x is None else str(x))


def fmt(x, decimals: int) -> str:
    """``x`` with ``decimals`` decimals, empty when ``None`` or not finite."""
    return "" if x is None or not np.isfinite(x) else f"{x:.{decimals}f}"


def table(table_id: str, header: list[str], rows: list[list[tuple[str, str]]], caption: str = "",
          row_attrs: list[str] | None = None) -> str:
    """An HTML table; each cell is (class, already-escaped text)."""
    out = [f'<table id="{table_id}" class="boresight">']
    if caption:
        out.append(f"<caption>{escape(caption)}</caption>")
    out.append("<thead><tr>" + "".join(f"<th>{escape(h)}</th>" for h in header) + "</tr></thead><tbody>")
    for k, row in enumerate(rows):
        attrs = f" {row_attrs[k]}" if row_attrs else ""
        out.append(f"<tr{attrs}>" + "".join(f'<td class="{c}">{t}</td>' for c, t in row) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


STYLE = """<style>
table.boresight {border-collapse: collapse; margin: 0.5em 0 1em 0; font-size: 13px;}
table.boresight th, table.boresight td {border: 1px solid #ccc; padding: 3px 8px; text-align: right;}
table.boresight th {background: #f3f3f3;}
table.boresight td.text, table.boresight td.camera, table.boresight td.reason {text-align: left;}
details {margin: 0.5em 0 1em 0;} summary {cursor: pointer; font-weight: bold;}
table.boresight caption {caption-side: top; text-align: left; font-weight: bold; padding: 4px 0;}
td.ok {color: #1a7f37;} td.failed {color: #c62828;}
</style>"""



def figure_png_base64(fig) -> str:
    """A matplotlib figure as base64 PNG (for an ``<img src="data:image/png;base64,...">``)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return base64.b64encode(buf.getvalue()).decode("ascii")
