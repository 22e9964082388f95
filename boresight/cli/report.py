"""``boresight report``: the session report notebook, executed and rendered."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError
from .common import guard, output_argument, report_error, session_folder
from .exit_codes import EXIT_HELP, add_exit_zero, verdict_exit
from .numbers import integer, real
from .requirements import add_requirement_options, requirement_overrides

__all__ = ["add_parser"]


def add_parser(sub):
    p = sub.add_parser("report", help="execute the report notebook on a session: report.html + result.json",
                       description="Writes the report even when a requirement fails. " + EXIT_HELP
                                   + " or a failed notebook cell (nothing is written then). --exit-zero keeps 0 "
                                     "for 3.")
    p.add_argument("session", help="session folder")
    output_argument(p, "--out", kind="folder", help="output folder (default: reports/<session folder name>/)")
    p.add_argument("--mc", type=integer(0, 10_000_000, unit="trials"), default=2000, metavar="N",
                   help="Monte Carlo trials (default 2000; 0 = off)")
    p.add_argument("--posterior-steps", type=integer(100, 1_000_000, unit="steps", off=0), default=1500, metavar="N",
                   help="the most emcee steps per camera of the posterior section, sampled until its chain is 50 "
                        "autocorrelation times long (default 1500; 0 = off)")
    p.add_argument("--lever-arm-m", type=real(0.001, 1000, unit="m"), default=1.0,
                   help="camera-AHRS separation for the parallax figure (m, default 1; not in the session)")
    p.add_argument("--pdf", action="store_true",
                   help="also print the page to report.pdf with a headless Chromium (chromium, chromium-browser, "
                        "google-chrome or $BORESIGHT_CHROMIUM)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--posterior", action="store_true",
                   help="the solve samples each camera's posterior (result.json cameras[].posterior) and the report "
                        "shows its intervals instead of sampling its own (no corner plots)")
    p.add_argument("--no-reuse", action="store_true",
                   help="solve again even when --out holds this report's result.json of the same input files, "
                        "software version and options (reused by default: re-rendering costs the figures only)")
    add_requirement_options(p)
    add_exit_zero(p)

    def run(args):
        out = Path(args.out) if args.out else Path("reports") / Path(args.session).resolve().name
        guard(args, inputs=[session_folder(args.session)], outputs={"--out": out})   # before any work
        check_bounds(args)                                                  # before the notebook starts
        from ..formats.paths import check_folder_output, write_marker
        check_folder_output(out, command="report", force=True, option="--out", force_flag=None)
        from ..reports.runner import ReportError
        from ..reports.session_run import run_report
        if args.pdf:
            from ..reports.pdf import find_chromium
            if find_chromium() is None:
                raise InputError("no Chromium found (looked for chromium, chromium-browser, google-chrome and "
                                 "$BORESIGHT_CHROMIUM): install one or print report.html from a browser",
                                 field="--pdf")
        try:
            result = run_report(args.session, out, mc_trials=args.mc, posterior_steps=args.posterior_steps,
                       lever_arm_m=args.lever_arm_m, requirements=requirement_overrides(args), progress=not args.quiet,
                       solve_posterior=args.posterior, reuse=not args.no_reuse, say=print)
        except ReportError as err:
            raise report_error(args, err) from None
        write_marker(out, command="report")
        print(f"wrote {out / 'report.html'}")
        if args.pdf:
            from ..reports.pdf import print_pdf
            try:
                print_pdf(out / 'report.html', out / 'report.pdf')
                print(f"wrote {out / 'report.pdf'}")                     # as given, like report.html
            except ReportError as err:
                raise report_error(args, err) from None
        verdict_exit((result.get("verdict") or {}).get("pass"), args)
    p.set_defaults(func=run)


def check_bounds(args) -> None:
    """Every numeric option of ``report`` within its bounds, named as typed (InputError), before any work."""
    from ..estimate.verdict import override_requirements
    from ..formats.session_spec import RequirementsSpec
    override_requirements(RequirementsSpec(), **requirement_overrides(args))     # the --require-* values
