"""``boresight solve``: each camera's rotation with respect to the body frame, printed and in result.json."""

from __future__ import annotations

import sys

from .common import guard, output_argument, session_folder
from .exit_codes import EXIT_HELP, add_exit_zero, verdict_exit
from .numbers import SEED, integer
from .requirements import add_requirement_options, requirement_overrides
from .table import format_table

__all__ = ["add_parser"]


def add_parser(sub):
    p = sub.add_parser("solve", help="solve a session: each camera's rotation with respect to the body frame",
                       description="Solves the session and prints each camera's rotation, its 1-sigma and the "
                                   "verdict against the requirements (session.toml [requirements] or --require-*). "
                                   + EXIT_HELP + " (or a refused solve). --exit-zero keeps 0 for 3.")
    p.add_argument("session", help="session folder")
    output_argument(p, "--json", kind="file", metavar="FILE", help="write the result JSON here")
    p.add_argument("--mc", type=integer(0, 10_000_000, unit="trials"), default=0, metavar="N",
                   help="also run an N-trial Monte Carlo of the whole procedure (mc_sigma_deg)")
    p.add_argument("--seed", type=SEED, default=0, help="Monte Carlo seed")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--weights", choices=("error-model", "equal"),
                   help="the estimator: error-model (generalised least squares with each point's modelled "
                        "covariance) or equal (the paper's q-method); default: the session's [solve] weights")
    p.add_argument("--estimate-position", nargs="?", const="true", choices=("true", "false", "auto"),
                   help="estimate each camera's position with its rotation (6-DoF, the survey as prior); "
                        "auto: when the targets span two distances; default: the session's [solve] estimate_position")
    p.add_argument("--posterior", action="store_true",
                   help="also sample each camera's posterior with emcee (result.json cameras[].posterior; the table "
                        "prints its 68 %% and 95 %% intervals)")
    p.add_argument("--posterior-steps", type=integer(100, 1_000_000, unit="steps"), default=20000, metavar="N",
                   help="the most emcee steps per camera with --posterior (default 20000): the sampler runs in "
                        "chunks of 200 steps until its chain (first quarter discarded) is 50 autocorrelation times "
                        "long, and warns only when N steps were not enough")
    add_requirement_options(p)
    add_exit_zero(p)

    def run(args):
        guard(args, inputs=[session_folder(args.session)], outputs={"--json": args.json})   # before any work
        from ..estimate.pipeline import solve_session
        from ..estimate.serialise import write_result
        from ..estimate.verdict import override_requirements, with_requirements
        from ..formats.session_spec import RequirementsSpec
        overrides = requirement_overrides(args)
        override_requirements(RequirementsSpec(), **overrides)   # bad values fail before the solve
        position = {"true": True, "false": False, "auto": "auto", None: None}[args.estimate_position]
        steps = args.posterior_steps if args.posterior else 0
        result = solve_session(args.session, mc_trials=args.mc, seed=args.seed, weights=args.weights,
                               estimate_position=position, posterior_steps=steps,
                               progress=not args.no_progress and sys.stderr.isatty())
        result = with_requirements(result, **overrides)
        print(format_table(result))
        if args.json:
            write_result(result, args.json)
        verdict_exit(_session_pass(result), args)
    p.set_defaults(func=run)


def _session_pass(result):
    """The session's verdict: True, False, or None (no requirement stated)."""
    from ..estimate.verdict import session_result_verdict
    return session_result_verdict(result, advice=False)["pass"]
