"""``boresight watch``: guide the acquisition while it happens (status.json, index.html, one line per window)."""

from __future__ import annotations

from .common import guard, output_argument, session_folder
from .exit_codes import REQUIREMENT_FAILED
from .numbers import integer, real
from .requirements import add_requirement_options, requirement_overrides

__all__ = ["add_parser"]


def add_parser(sub):
    p = sub.add_parser("watch", help="watch a session folder being filled: each window used or rejected, each "
                                     "camera's sigma and verdict, where to put the next point, when done")
    p.add_argument("session", help="session folder being filled (only read)")
    output_argument(p, "--out", kind="folder", required=True, metavar="DIR",
                    help="folder for status.json and index.html (not inside the session folder)")
    p.add_argument("--until-done", action="store_true",
                   help="stop when every camera meets the requirements (exit 0)")
    p.add_argument("--timeout", type=real(0, 31_622_400, unit="s"), metavar="S",
                   help="stop after S seconds; exit 3 if the requirements were not met by then")
    p.add_argument("--poll-s", type=real(0.01, 3600, unit="s"), default=1.0, metavar="X",
                   help="seconds between looks (default 1)")
    p.add_argument("--grace-s", type=real(0, 86400, unit="s"), default=30.0, metavar="S",
                   help="seconds a closed window's image may stay unreadable before it rejects the window "
                        "(default 30)")
    p.add_argument("--next", type=integer(0, 20), default=3, metavar="N", dest="n_next",
                   help="next placements suggested (default 3)")
    add_requirement_options(p)

    def run(args):
        import sys

        guard(args, inputs=[session_folder(args.session)], outputs={"--out": args.out})   # before any work
        from ..estimate.verdict import override_requirements
        from ..formats.session_spec import RequirementsSpec
        from ..watch.run import watch
        overrides = requirement_overrides(args)
        override_requirements(RequirementsSpec(), **overrides)        # bad values fail before watching
        done = watch(args.session, args.out, until_done=args.until_done, timeout_s=args.timeout,
                     poll_s=args.poll_s, overrides=overrides, grace_s=args.grace_s, n_next=args.n_next)
        if not done:                                # the --timeout ran out before the requirements were met
            sys.exit(REQUIREMENT_FAILED)
    p.set_defaults(func=run)
