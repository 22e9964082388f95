"""``boresight combine``: one estimate per camera from several sessions."""

from __future__ import annotations

from ..errors import InputError
from .common import guard, output_argument
from .numbers import ALPHA

__all__ = ["add_parser"]


def add_parser(sub):
    p = sub.add_parser("combine", help="one estimate per camera from several sessions (e.g. different headings)",
                       description="S are session folders (solved first) or result.json files (or report folders "
                                   "holding one). Per camera in every session: the inverse-covariance-weighted mean "
                                   "of the rotations (in the tangent space of the rotation), its covariance, the "
                                   "chi-square of the sessions' deviations from it (3 (K - 1) dof), and consistent "
                                   "when boresight compare's pod test of each session against the combination of the "
                                   "others calls none moved (Holm over the sessions, family-wise alpha). Independent "
                                   "sessions share no common-mode error, but a "
                                   "constant AHRS bias in the body frame repeats unless the aircraft is re-levelled "
                                   "and re-headed. Exit code 0, 2 on bad input.")
    p.add_argument("sessions", nargs="+", metavar="S", help="session folders or result.json files (two or more)")
    output_argument(p, "--json", kind="file", metavar="FILE",
                    help="write the combination (schema boresight.combine/1) here")
    p.add_argument("--alpha", type=ALPHA, default=0.01,
                   help="false-alarm probability of the consistency test (default 0.01)")

    def run(args):
        guard(args, inputs=args.sessions, outputs={"--json": args.json})   # before any work
        import json

        from .common import load_result
        if len(args.sessions) < 2:
            raise InputError(f"give at least two sessions to combine, got {len(args.sessions)}", field="S")
        results = [load_result(s) for s in args.sessions]   # checked before scipy's stack is imported
        from ..estimate.combine import combine_results, format_combine
        from ..formats.output import atomic_write_text
        cmb = combine_results(results, alpha=args.alpha, names=[str(s) for s in args.sessions])
        print(format_combine(cmb))
        if args.json:
            atomic_write_text(args.json, json.dumps(cmb, indent=1, allow_nan=False) + "\n")
    p.set_defaults(func=run)
