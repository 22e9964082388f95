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
import tempfile
from importlib import resources
from pathlib import Path

from ..errors import InputError, SolveError

__all__ = ["ReportError", "notebook_path", "to_html", "execute_to_html", "run_notebook"]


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


def to_html(nb) -> str:
    """The executed notebook as one self-contained HTML page, code and prompts hidden. nbconvert's CDN
    script tags (require.js, MathJax) are dropped: the reports have no widgets and no math, and a page
    to e-mail must load nothing from the network."""
    from nbconvert import HTMLExporter

    exporter = HTMLExporter(exclude_input=True, exclude_input_prompt=True, exclude_output_prompt=True)
    body, _ = exporter.from_notebook_node(nb)
    return re.sub(r'<script[^>]*\ssrc="https?://[^"]*"[^>]*>\s*</script>', "", body)


def execute_to_html(notebook: Path, parameters: dict, staging: Path, name: str,
                    timeout_s: float | None) -> str:
    """Execute ``notebook`` with papermill (``parameters`` injected, working folder ``staging``), keep the
    executed copy as ``staging/name`` and return it rendered by :func:`to_html`. A failing cell raises
    its error as ``InputError``/``SolveError`` or a one-line ``ReportError``."""
    import nbformat
    import papermill
    from papermill.exceptions import PapermillExecutionError

    try:
        papermill.execute_notebook(str(notebook), str(staging / name), parameters=dict(parameters),
                                   kernel_name="python3", progress_bar=False, log_output=False,
                                   cwd=str(staging), execution_timeout=timeout_s,
                                   extra_arguments=["--Application.log_level=ERROR"])
    except PapermillExecutionError as err:
        raise execution_error(err) from None
    return to_html(nbformat.read(staging / name, as_version=4))


def run_notebook(name: str, parameters: dict, out, html_name: str, outputs: tuple[str, ...], *,
                 timeout_s: float | None = 600, staging_parameter: str | None = None) -> Path:
    """Execute the packaged notebook ``name`` in a staging folder next to ``out``, write the page as
    ``html_name`` there, then move ``outputs`` (file names in the staging folder, the page last) into
    ``out`` by atomic renames. ``staging_parameter``: the notebook parameter that receives the staging
    folder (where the notebook writes its own outputs). Returns the path of the page in ``out``."""
    out = Path(out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp"))
    try:
        params = dict(parameters)
        if staging_parameter:
            params[staging_parameter] = str(staging)
        page = execute_to_html(notebook_path(name), params, staging, name, timeout_s)
        (staging / html_name).write_text(page, encoding="utf-8")
        out.mkdir(parents=True, exist_ok=True)
        for f in outputs:
            os.replace(staging / f, out / f)
        return out / html_name
    finally:
        shutil.rmtree(staging, ignore_errors=True)
