"""``boresight batch``: many sessions reported, compared in index.html."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from .common import guard, output_argument
from .exit_codes import EXIT_ZERO_HELP
from .numbers import integer
from .requirements import add_requirement_options, requirement_overrides

__all__ = ["add_parser"]


def add_parser(sub):
    p = sub.add_parser("batch", help="report many sessions in parallel and compare them in index.html",
                       description="Reports every session into OUT/<name>/ and writes OUT/index.html and "
                                   "OUT/index.json (schema boresight.batch/1, the same counts): sessions in date "
                                   "order, 'N sessions: P pass, F fail, R no requirement, E not reported; M "
                                   "cameras moved', each camera's "
                                   "verdict against the requirements (PASS, FAIL with the failing checks, or no "
                                   "requirement) and its change from the previous session tested as boresight "
                                   "compare does (the pod, family-wise p < 0.01). Exit codes: 0 every session "
                                   "reported and no stated requirement failed; 3 a stated requirement failed in "
                                   "some session; 1 some sessions could not be reported (each is one row of "
                                   "index.html with its reason, and one line on stderr; takes precedence over "
                                   "3); 2 bad input (e.g. an unwritable OUT). --exit-zero keeps 0 for 3.")
    p.add_argument("sessions", nargs="+", help="session folders")
    output_argument(p, "--out", kind="folder", required=True,
                    help="output folder: one sub-folder per session and index.html")
    p.add_argument("--jobs", type=integer(1, 256, unit="processes"), default=None,
                   help="parallel processes (default: CPUs)")
    p.add_argument("--mc", type=integer(0, 1_000_000, unit="trials"), default=2000, metavar="N",
                   help="Monte Carlo trials (default 2000; 0 = off)")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.add_argument("--exit-zero", action="store_true", help=EXIT_ZERO_HELP + "; a session not reported still exits 1")
    add_requirement_options(p)

    def run(args):
        guard(args, inputs=args.sessions, outputs={"--out": args.out})   # before any work
        from ..estimate.verdict import override_requirements
        from ..formats.paths import check_folder_output
        from ..formats.session_spec import RequirementsSpec
        from ..reports.batch import run_batch, summary_text
        from .exit_codes import FAILED_RUN, verdict_exit
        overrides = requirement_overrides(args)
        override_requirements(RequirementsSpec(), **overrides)   # bad values fail before any report
        check_folder_output(args.out, command="batch", force=True, option="--out", force_flag=None)
        rows = run_batch(args.sessions, args.out, jobs=args.jobs, mc_trials=args.mc, progress=not args.quiet,
                         requirements=overrides or None)
        from ..formats.paths import write_marker
        write_marker(args.out, command="batch")
        failed = [r for r in rows if not r["ok"]]
        for r in failed:
            print(f"boresight batch: {r['name']}: {r['error']}", file=sys.stderr)
        counts = json.loads((Path(args.out) / "index.json").read_text())["counts"]   # what the page states
        print(f"wrote {Path(args.out) / 'index.html'} and index.json: {summary_text(counts)}")
        if failed:
            raise SystemExit(FAILED_RUN)
        verdict_exit(False if counts["fail"] else None, args)
    p.set_defaults(func=run)
