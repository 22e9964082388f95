"""HTML building blocks of the reports: escaping, number formatting, tables with ids, the shared style.

Tables are plain HTML with an ``id`` and one ``<td class=KEY>`` per cell so that a test or a script can
find a value; numbers are printed at the precision the caller asks for and empty when not finite.
"""

from __future__ import annotations

import base64
import html
import io

import numpy as np

__all__ = ["STYLE", "PRINT_SCALE", "escape", "fmt", "plural", "table", "figure_png", "figure_png_base64",
           "figure_img", "Shown", "show_figure"]


def escape(x) -> str:
    """HTML-escaped text of ``x`` (``None`` -> empty)."""
    return html.escape("" if x is None else str(x))


def fmt(x, decimals: int) -> str:
    """``x`` with ``decimals`` decimals, empty when ``None`` or not finite."""
    return "" if x is None or not np.isfinite(x) else f"{x:.{decimals}f}"


def plural(n: int, word: str, words: str | None = None) -> str:
    """``1 point``, ``2 points`` (``words``: an irregular plural)."""
    return f"{n} {word if n == 1 else (words or word + 's')}"


def table(table_id: str, header: list[str], rows: list[list[tuple]], caption: str = "",
          row_attrs: list[str] | None = None) -> str:
    """An HTML table; each cell is (class, already-escaped text) or (class, text, extra attributes), e.g.
    ``("reason", text, 'colspan="5"')``."""
    out = [f'<table id="{table_id}" class="boresight">']
    if caption:
        out.append(f"<caption>{escape(caption)}</caption>")
    out.append("<thead><tr>" + "".join(f"<th>{escape(h)}</th>" for h in header) + "</tr></thead><tbody>")
    for k, row in enumerate(rows):
        attrs = f" {row_attrs[k]}" if row_attrs else ""
        out.append(f"<tr{attrs}>" + "".join(f'<td class="{c[0]}"{" " + c[2] if len(c) > 2 else ""}>{c[1]}</td>'
                                            for c in row) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


#: the print style sheet prints a figure at this fraction of its size on screen (CSS px), at most the page width
PRINT_SCALE = 0.75

STYLE = """<style>
table.boresight {border-collapse: collapse; margin: 0.5em 0 1em 0; font-size: 13px;}
table.boresight th, table.boresight td {border: 1px solid #ccc; padding: 3px 8px; text-align: right;}
table.boresight th {background: #f3f3f3;}
table.boresight td.text, table.boresight td.camera, table.boresight td.reason {text-align: left;}
details {margin: 0.5em 0 1em 0;} summary {cursor: pointer; font-weight: bold;}
table.boresight caption {caption-side: top; text-align: left; font-weight: bold; padding: 4px 0;}
td.ok, td.pass, span.pass {color: #1a7f37;} td.failed, td.fail, span.fail {color: #c62828;}
td.pass, td.fail, td.none {font-weight: bold;} td.none, span.none {color: #6b6b6b;}
td.moved {color: #c62828; font-weight: bold;} table.boresight td.change {text-align: left;}
div.verdict {border: 2px solid #999; padding: 0.4em 0.8em; margin: 0.5em 0 1em 0; font-size: 15px;}
div.verdict.pass {border-color: #1a7f37; background: #eef8f0;}
div.verdict.fail {border-color: #c62828; background: #fdeeee;}
ul.rejected {margin: 0.2em 0 1em 0; font-size: 13px;}
div.warning {border-left: 4px solid #c62828; background: #fff4e5; padding: 0.3em 0.8em; margin: 0.2em 0 1em 0;
  font-size: 13px;} div.warning ul {margin: 0.2em 0;}
table.boresight tr.gimbal td {background: #fff4e5;}
p.note {font-size: 13px; color: #444;}
img.figure {max-width: 100%; height: auto;}
@media print {
  @page {size: A4; margin: 12mm 10mm;}
  body {font-size: 10pt;}
  img.figure, div.verdict, div.warning, table.boresight tr, figure {break-inside: avoid; page-break-inside: avoid;}
  img.figure {width: calc(var(--w, 1000px) * """ + str(PRINT_SCALE) + """); max-width: 100%; max-height: 240mm;
    height: auto; object-fit: contain;}
  img.figure.half {width: 100%;}
  div.output_area:has(img.figure.half) {display: inline-block; width: 49.5%; vertical-align: top;}
  table.boresight {font-size: 8pt;}
  table.boresight thead {display: table-header-group;}
  table.boresight caption, h1, h2, h3 {break-after: avoid; page-break-after: avoid;}
  details > summary {list-style: none;} details > summary::-webkit-details-marker {display: none;}
  details.appendix {display: none;}   /* a long table's whole: printed as its summary and the CSV appendix */
  a.anchor-link, .jp-InternalAnchorLink {display: none;}
  .jp-Cell, .jp-OutputArea, .jp-OutputArea-child, .jp-OutputArea-output {overflow: visible !important;}
}
</style>
<script>window.addEventListener("beforeprint",
  () => document.querySelectorAll("details:not(.appendix)").forEach(d => d.open = true));</script>"""


def figure_png(fig, dpi: int = 100) -> bytes:
    """A matplotlib figure as a compact PNG: rendered at ``dpi``, then reduced to a 256-colour palette
    (no dithering, so lines and text stay crisp); line plots shrink about 3x, and a palette PNG is smaller
    than matplotlib's SVG (text as paths) for every figure of the reports.

    The figure is drawn once by Agg and its pixel buffer quantized directly (no intermediate PNG to encode
    and decode, no ``optimize`` pass): a third faster than ``savefig`` then re-encode, for a file about 5%
    larger (``benchmarks/bench_figure_png.py``). The figure's own dpi is left as it was."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    dpi_before = fig.dpi
    try:
        fig.set_dpi(dpi)
        canvas.draw()
        rgba = Image.frombuffer("RGBA", canvas.get_width_height(physical=True), canvas.buffer_rgba(),
                                "raw", "RGBA", 0, 1)
        img = rgba.convert("RGB")
    finally:
        fig.set_dpi(dpi_before)
    img = img.quantize(256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    out = io.BytesIO()
    img.save(out, format="png")
    return out.getvalue()


def figure_png_base64(fig, dpi: int = 100) -> str:
    """:func:`figure_png` as base64 (for an ``<img src="data:image/png;base64,...">``)."""
    return base64.b64encode(figure_png(fig, dpi)).decode("ascii")


def figure_img(fig, alt: str, dpi: int = 100, half: bool = False) -> str:
    """An ``<img class="figure">`` holding the figure as an embedded compact PNG, its size in CSS pixels (also
    as ``--w`` for the print style sheet, which prints it at :data:`PRINT_SCALE` of that, at most the page
    width). ``half``: one of a series (one per camera) printed two to a row, each half the page width."""
    png = figure_png(fig, dpi)
    w, h = (int(round(x * 100 / dpi)) for x in _png_size(png))
    return (f'<img class="figure{" half" if half else ""}" alt="{escape(alt)}" width="{w}" height="{h}" '
            f'style="--w: {w}px" src="data:image/png;base64,{base64.b64encode(png).decode("ascii")}">')


def _png_size(png: bytes) -> tuple[int, int]:
    return int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")


class Shown:
    """What a notebook cell displays: an HTML fragment (``_repr_html_``), e.g. a figure as
    :func:`figure_img`."""

    def __init__(self, html_text: str):
        self.html = html_text

    def _repr_html_(self) -> str:
        return self.html


def show_figure(fig, alt: str = "figure", dpi: int = 100, half: bool = False) -> Shown:
    """A figure for ``display()``: one compact embedded PNG with alt text (not matplotlib's inline PNG);
    ``half``: printed two to a row (see :func:`figure_img`)."""
    return Shown(figure_img(fig, alt, dpi, half))
