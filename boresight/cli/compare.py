"""``boresight compare``: has a camera moved between two sessions?"""

from __future__ import annotations

from .common import guard, output_argument
from .numbers import ALPHA

__all__ = ["add_parser"]


def add_parser(sub):
    p = sub.add_parser("compare", help="has a camera moved? compare two sessions, the pod tested",
                       description="OLD and NEW are session folders (solved first) or result.json files (or "
                                   "report folders holding one). Tests every camera's change (3 dof, its two "
                                   "covariances added), every pair's relative change (where the session's common "
                                   "errors cancel) and the pod jointly (3K dof), with the false-alarm rate "
                                   "controlled over all of them (Holm at alpha); then names what moved as the "
                                   "simplest explanation the data do not reject (sets of re-mounted cameras, with "
                                   "or without a common change of the AHRS or whole pod, each fitted to every "
                                   "change at once): per camera moved, not moved or undecided, and each camera's "
                                   "detectable change (80 % power). Exit code 0, 2 on bad input.")
    p.add_argument("old", help="the earlier session folder or result.json")
    p.add_argument("new", help="the later session folder or result.json")
    output_argument(p, "--json", kind="file", metavar="FILE",
                    help="write the comparison (schema boresight.compare/3) here")
    p.add_argument("--alpha", type=ALPHA, default=0.01,
                   help="family-wise false-alarm probability: two sessions of the same mounting called moved "
                        "(default 0.01)")

    def run(args):
        guard(args, inputs=[args.old, args.new], outputs={"--json": args.json})   # before any work
        import json

        from .common import load_result
        old, new = load_result(args.old), load_result(args.new)   # checked before scipy's stack is imported:
        from ..estimate.compare import compare_results, format_compare  # a hostile file is refused lighter
        from ..formats.output import atomic_write_text
        cmp = compare_results(old, new, alpha=args.alpha, old_name=str(args.old), new_name=str(args.new))
        print(format_compare(cmp))
        if args.json:
            atomic_write_text(args.json, json.dumps(cmp, indent=1, allow_nan=False) + "\n")
    p.set_defaults(func=run)
