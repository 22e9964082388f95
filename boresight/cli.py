"""Command line: ``boresight simulate|solve|report|batch|plan|calibrate-intrinsics``.

Each sub-command is registered by an ``_add_<name>(subparsers)`` function that sets ``func``.
Bad input (``InputError``) and refused solves (``SolveError``) print one line on stderr and exit 2.
"""

from __future__ import annotations

import argparse
import sys

from .errors import InputError, SolveError


def _add_simulate(sub):
    p = sub.add_parser("simulate", help="write a simulated session folder with a known truth")
    p.add_argument("out", help="output session folder")
    p.add_argument("--preset", default="paper", help="simulation preset (default: paper)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--force", action="store_true", help="overwrite an existing folder")

    def run(args):
        from .simulate import simulate_session
        simulate_session(args.out, preset=args.preset, seed=args.seed, overwrite=args.force)
        print(f"wrote simulated session {args.out}")
    p.set_defaults(func=run)


def _add_solve(sub):
    p = sub.add_parser("solve", help="solve a session: each camera's rotation with respect to the body frame")
    p.add_argument("session", help="session folder")
    p.add_argument("--json", metavar="FILE", help="write the result JSON here")

    def run(args):
        from .pipeline import format_table, solve_session, write_result
        result = solve_session(args.session)
        print(format_table(result))
        if args.json:
            write_result(result, args.json)
    p.set_defaults(func=run)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="boresight", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (_add_simulate, _add_solve):
        add(sub)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except (InputError, SolveError) as err:
        print(f"boresight {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"boresight {args.command}: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
