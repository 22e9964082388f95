"""``run_report``: the session report notebook executed into a folder (papermill in a staging folder, atomic moves:
:func:`boresight.reports.runner.run_notebook`), its earlier solve reused when nothing changed
(:mod:`boresight.reports.reuse`). Apart from :mod:`boresight.reports.session_report` (the tables the notebook shows),
so that the process that only starts the notebook does not import what the notebook's kernel imports (pandas,
scipy, the error model: about a second before the kernel starts); ``session_report`` re-exports it."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError
from ..formats.result_json import read_result_json
from .appendix import APPENDICES
from .runner import run_notebook

__all__ = ["NOTEBOOK_NAME", "OUTPUTS", "title_text", "run_report"]

NOTEBOOK_NAME = "session_report.ipynb"
OUTPUTS = ("result.json", NOTEBOOK_NAME, "report.html")   # report.html last: it is what a reader opens


def _first_date(data: dict) -> str:
    starts = sorted(str(a["start"]) for a in data.get("acquisitions", []) if a.get("start"))
    return starts[0][:10] if starts else ""


def title_text(data: dict) -> str:
    """The page title from result.json: session, date of its first acquisition, cameras."""
    cams = ", ".join(c["id"] for c in data.get("cameras", []))
    date = _first_date(data)
    return (f"Boresight report: {data.get('session', '')}" + (f", {date}" if date else "")
            + (f" ({cams})" if cams else ""))


def run_report(session, out=None, *, mc_trials: int = 2000, posterior_steps: int = 1500,
               lever_arm_m: float = 1.0, timeout_s: float | None = 600, requirements: dict | None = None,
               progress: bool = False, solve_posterior: bool = False, reuse: bool = True, say=None) -> dict:
    """Report one session into the folder ``out`` (default ``reports/<session name>/``); returns the
    result dict (``result.json``). ``requirements``: overrides of session.toml ``[requirements]``
    ({key: value}, :func:`boresight.estimate.verdict.override_requirements`); ``progress``: a bar per
    notebook section on stderr; ``solve_posterior``: the solve samples each camera's posterior
    (``posterior_steps`` steps at most; result.json ``cameras[].posterior``) and the posterior section shows it
    (its intervals, no corner plot), instead of the notebook sampling its own; ``reuse``: when ``out`` holds the
    solve of an earlier report of the same inputs, software and options (:mod:`boresight.reports.reuse`), its
    result.json is reused (not solved again), said by calling ``say`` (a function of one line of text) when
    given. Raises ``InputError``/``SolveError``/``ReportError``."""
    from . import reuse as kept

    session = Path(session).resolve()
    if not session.is_dir():
        raise InputError("session folder not found", file=session)
    overrides = {k: (list(v) if isinstance(v, tuple) else v) for k, v in (requirements or {}).items() if v is not None}
    if overrides:
        from ..estimate.verdict import override_requirements
        from ..formats.session_spec import RequirementsSpec
        override_requirements(RequirementsSpec(), **overrides)        # bad values fail before a kernel starts
    out = Path(out) if out is not None else Path("reports") / session.name
    options = kept.solve_options(mc_trials=mc_trials, posterior_steps=posterior_steps,
                                 solve_posterior=solve_posterior, requirements=overrides)
    reuse_from = str(out.resolve()) if reuse and kept.reusable(out, session, options) else ""
    if reuse_from and say is not None:
        say(f"reusing {out / 'result.json'} (the same input files, software version and options): not solved again")
    params = {"session": str(session), "mc_trials": int(mc_trials), "posterior_steps": int(posterior_steps),
              "lever_arm_m": float(lever_arm_m), "requirements": overrides,
              "solve_posterior": bool(solve_posterior), "reuse_from": reuse_from, "solve_options": options}

    def title(staging):
        return title_text(read_result_json(staging / "result.json"))

    page = run_notebook(NOTEBOOK_NAME, params, out, "report.html", OUTPUTS, timeout_s=timeout_s,
                        staging_parameter="out", title=title, progress="report" if progress else None,
                        optional_outputs=APPENDICES + (kept.SOLVE_FILE, kept.KEY_FILE))
    return read_result_json(page.parent / "result.json")      # the one reader: batch and report use its dict
