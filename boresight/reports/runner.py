"""One notebook runner for every report: papermill executes a packaged notebook with parameters in a staging
folder, nbconvert renders it to one self-contained HTML page, and only a complete set of outputs is moved
into the output folder (atomic renames), so a failed run never leaves a half-written report.

The notebooks are package data (``boresight/notebooks/``), found with :mod:`importlib.resources`, so a
wheel install works as well as an editable one.
"""

from __future__ import annotations

import os
import re
import shutil
import sys
import tempfile
import threading
from importlib import resources
from pathlib import Path

from ..errors import InputError, SolveError

__all__ = ["ReportError", "PAGE_STYLE", "notebook_path", "to_html", "execute_to_html", "run_notebook"]


class ReportError(Exception):
    """The report could not be made (a notebook cell failed for another reason than bad input)."""


def notebook_path(name: str) -> Path:
    """Path of the packaged notebook ``name`` (e.g. ``session_report.ipynb``)."""
    p = resources.files("boresight") / "notebooks" / name
    if not p.is_file():
        raise ReportError(f"report notebook {name} is not in the installed package (boresight/notebooks/)")
    return Path(str(p))


def execution_error(err) -> Exception:
    """The papermill failure as the library's own error, one line."""
    ename = getattr(err, "ename", type(err).__name__)
    evalue = " ".join(str(getattr(err, "evalue", err)).split())
    if ename == "InputError":
        return InputError(evalue)
    if ename == "SolveError":
        return SolveError(evalue)
    cell = getattr(err, "exec_count", None)
    return ReportError(f"report notebook failed{f' in cell {cell}' if cell else ''}: {ename}: {evalue}")


PAGE_STYLE = """<style>
body {font-family: system-ui, -apple-system, "Segoe UI", "DejaVu Sans", sans-serif; color: #222; line-height: 1.4;
      max-width: 1250px; margin: 1em auto; padding: 0 1em;}
h1 {font-size: 1.6em; margin-bottom: 0.2em;} h2 {border-bottom: 1px solid #ddd; margin-top: 1.6em;}
a.anchor-link {visibility: hidden; text-decoration: none; margin-left: 0.3em; color: #999;}
h1:hover a.anchor-link, h2:hover a.anchor-link, h3:hover a.anchor-link {visibility: visible;}
.output_area img {max-width: 100%; height: auto;}
pre {white-space: pre-wrap;} code {background: #f4f4f4; padding: 0 0.2em;}
.output_stderr {background: #fdd;}
@media print {body {max-width: none; margin: 0; padding: 0;} a.anchor-link {display: none;}
  .output_area img {break-inside: avoid; page-break-inside: avoid;}}
</style>"""


def to_html(nb, title: str | None = None) -> str:
    """The executed notebook as one self-contained HTML page: nbconvert's ``basic`` template (the cells'
    outputs, code and prompts hidden) in a page of its own with a small style sheet (screen and print,
    :data:`boresight.reports.html.STYLE`), ``title`` (when given, else the notebook's metadata ``title``)
    as its ``<title>``. The page loads nothing from the network: no script or style sheet from elsewhere
    (the lab template's 250 kB of CSS and its MathJax and Mermaid loaders are not needed without math)."""
    from nbconvert import HTMLExporter

    from .html import STYLE, escape

    exporter = HTMLExporter(template_name="basic", exclude_input=True, exclude_input_prompt=True,
                            exclude_output_prompt=True)
    body, _ = exporter.from_notebook_node(nb)
    body = re.sub(r'<script[^>]*\ssrc="https?://[^"]*"[^>]*>\s*</script>', "", body)
    name = title or nb.metadata.get("title") or "boresight report"
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{escape(name)}</title>\n{PAGE_STYLE}\n{STYLE}\n</head>\n<body>\n{body}\n</body></html>\n")


def _import_exporter() -> None:
    """Import nbconvert's HTML exporter (what :func:`to_html` needs), its errors left to :func:`to_html`."""
    try:
        from nbconvert import HTMLExporter  # noqa: F401
    except Exception:  # noqa: BLE001 - to_html imports it again and reports the error
        pass


def execute_to_html(notebook: Path, parameters: dict, staging: Path, name: str,
                    timeout_s: float | None, title=None, progress: str | None = None) -> str:
    """Execute ``notebook`` with papermill (``parameters`` injected, working folder ``staging``), keep the
    executed copy as ``staging/name`` and return it rendered by :func:`to_html`. ``title``: the page title,
    or a function of the staging folder returning it (called after the run); ``progress``: the label of
    papermill's progress bar on stderr (one step per cell, the section named by the cells'
    ``papermill_description``), ``None`` for none. A failing cell raises its error as
    ``InputError``/``SolveError`` or a one-line ``ReportError``."""
    import nbformat
    import papermill
    from papermill.exceptions import PapermillExecutionError

    bar = {"desc": progress, "leave": False, "file": sys.stderr} if progress else False
    # nbconvert's imports (~0.8 s) in a thread while the kernel runs the cells: this process only waits for it
    preload = threading.Thread(target=_import_exporter, daemon=True)
    preload.start()
    try:
        # the kernel logs only critical errors: the cells' own errors come back through the notebook, and a
        # kernel interrupted at shutdown ("KeyboardInterrupt caught in kernel") is not the user's business
        # written once, when done (not at each cell's start and end: 60 writes of a notebook growing to a megabyte)
        nb = papermill.execute_notebook(str(notebook), str(staging / name), parameters=dict(parameters),
                                        kernel_name="python3", progress_bar=bar, log_output=False,
                                        cwd=str(staging), execution_timeout=timeout_s,
                                        request_save_on_cell_execute=False,
                                        extra_arguments=["--Application.log_level=CRITICAL"])
    except PapermillExecutionError as err:
        raise execution_error(err) from None
    preload.join()
    page_title = title(staging) if callable(title) else title
    return to_html(nbformat.from_dict(nb), page_title)


def run_notebook(name: str, parameters: dict, out, html_name: str, outputs: tuple[str, ...], *,
                 timeout_s: float | None = 600, staging_parameter: str | None = None, title=None,
                 progress: str | None = None, optional_outputs: tuple[str, ...] = ()) -> Path:
    """Execute the packaged notebook ``name`` in a staging folder next to ``out``, write the page as
    ``html_name`` there, then move ``outputs`` (file names in the staging folder, the page last) into
    ``out`` by atomic renames. ``staging_parameter``: the notebook parameter that receives the staging
    folder (where the notebook writes its own outputs); ``title``, ``progress``: see
    :func:`execute_to_html`; ``optional_outputs``: files the notebook may write (the report's CSV appendices),
    moved before the page when written and removed from ``out`` when not (no stale appendix of an earlier
    run). Returns the path of the page in ``out``."""
    out = Path(out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp"))
    try:
        params = dict(parameters)
        if staging_parameter:
            params[staging_parameter] = str(staging)
        page = execute_to_html(notebook_path(name), params, staging, name, timeout_s, title, progress)
        (staging / html_name).write_text(page, encoding="utf-8")
        out.mkdir(parents=True, exist_ok=True)
        for f in optional_outputs:
            if (staging / f).is_file():
                os.replace(staging / f, out / f)
            else:
                (out / f).unlink(missing_ok=True)
        for f in outputs:
            os.replace(staging / f, out / f)
        return out / html_name
    finally:
        shutil.rmtree(staging, ignore_errors=True)
