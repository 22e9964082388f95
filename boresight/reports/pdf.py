"""report.html -> report.pdf with a headless Chromium (its "Print to PDF", the page's print style sheet:
A4, no figure or table row cut across pages, table headers repeated, collapsed sections opened).

Chromium is looked for as ``$BORESIGHT_CHROMIUM``, then ``chromium``, ``chromium-browser``,
``google-chrome`` on the PATH; it runs with a fresh profile and no network services.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from .runner import ReportError

__all__ = ["CHROMIUM_NAMES", "find_chromium", "chromium_command", "print_pdf"]

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")


def find_chromium() -> str | None:
    """Path of a Chromium executable, or ``None``."""
    env = os.environ.get("BORESIGHT_CHROMIUM")
    if env:
        return shutil.which(env)
    return next((p for p in map(shutil.which, CHROMIUM_NAMES) if p), None)


def chromium_command(chromium: str, profile: str) -> list[str]:
    """A headless Chromium without sandbox, GPU, first-run or background network services, with its own
    profile folder."""
    return [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
            "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
            "--disable-extensions", "--hide-scrollbars", f"--user-data-dir={profile}"]


def print_pdf(html_path, pdf_path, *, timeout_s: float = 120) -> Path:
    """Print ``html_path`` to ``pdf_path`` (written atomically: a temporary file beside it, then a
    rename). Raises ``ReportError`` when no Chromium is found or it fails."""
    chromium = find_chromium()
    if chromium is None:
        raise ReportError("no Chromium found (chromium, chromium-browser, google-chrome or $BORESIGHT_CHROMIUM)")
    html_path, pdf_path = Path(html_path).resolve(), Path(pdf_path).resolve()
    tmp = pdf_path.with_name(f".{pdf_path.name}.tmp")
    with tempfile.TemporaryDirectory(prefix="boresight-chromium-") as profile:
        cmd = chromium_command(chromium, profile) + [
            "--no-pdf-header-footer", "--run-all-compositor-stages-before-draw", "--virtual-time-budget=5000",
            f"--print-to-pdf={tmp}", html_path.as_uri()]
        try:
            run = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
        except subprocess.TimeoutExpired:
            tmp.unlink(missing_ok=True)
            raise ReportError(f"Chromium did not print {html_path.name} within {timeout_s:g} s") from None
    if run.returncode != 0 or not tmp.is_file() or tmp.stat().st_size == 0:
        tmp.unlink(missing_ok=True)
        last = (run.stderr.strip().splitlines() or ["no output"])[-1]
        raise ReportError(f"Chromium could not print {html_path.name} (exit {run.returncode}): {last}")
    os.replace(tmp, pdf_path)
    return pdf_path
