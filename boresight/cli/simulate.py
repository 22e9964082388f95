"""``boresight simulate``: a simulated session folder with a known truth."""

from __future__ import annotations

from ..errors import InputError
from ..simulate.preset_help import PRESET_HELP
from .common import guard, output_argument
from .numbers import SEED, real, shown

#: one angle of ``--move`` (deg)
MOVE_DEG = real(-180, 180, unit="deg")

__all__ = ["add_parser", "parse_move", "PRESET_HELP"]


def parse_move(values) -> dict:
    """``--move ID:DYAW,DPITCH,DROLL`` values (deg) -> {camera id: (d_yaw, d_pitch, d_roll)}; bad text raises
    ``InputError`` naming ``--move``."""
    out = {}
    for text in values or ():
        cam, sep, rest = text.partition(":")
        parts = rest.split(",")
        if not sep or not cam or len(parts) != 3:
            raise InputError(f"{shown(text)!r}: expected ID:DYAW,DPITCH,DROLL (deg), e.g. colour:0.5,0,0",
                             field="--move")
        angles = tuple(MOVE_DEG.parse(x.strip(), "--move") for x in parts)
        if cam in out:
            raise InputError(f"camera {cam!r} moved twice", field="--move")
        out[cam] = angles
    return out


def add_parser(sub):
    p = sub.add_parser("simulate", help="write a simulated session folder with a known truth")
    output_argument(p, "out", kind="folder", metavar="OUT", help="output session folder")
    p.add_argument("--preset", default="paper",
                   help="simulation preset (boresight.simulate.PRESETS): "
                        + "; ".join(f"{k} = {v}" for k, v in PRESET_HELP.items()))
    p.add_argument("--seed", type=SEED, default=0, help="random seed of every error drawn (default 0)")
    p.add_argument("--move", action="append", metavar="ID:DYAW,DPITCH,DROLL", default=[],
                   help="add these angles (deg, 3-2-1) to camera ID's true mounting: a re-mounted camera, the same "
                        "seed drawing the same errors (repeatable, one per camera)")
    p.add_argument("--state-diameter", action="store_true",
                   help="state the target antenna's diameter in session.toml ([target] diameter_m): the solve's "
                        "first search looks only for discs of that size")
    p.add_argument("--marks", action="store_true",
                   help="add four reference marks of the airframe ([[marks]], their RTK surveys gnss/mark-*.pos) and "
                        "mount the AHRS 0.4/-0.25/0.2 deg off the airframe's axes with a 0.3 deg heading bias "
                        "(truth.json datum)")
    p.add_argument("--force", action="store_true",
                   help="replace a session folder that boresight simulate wrote (atomically; never another folder)")
    p.add_argument("--live", action="store_true",
                   help="write the session as a test day does: the files grow in time order (for boresight watch)")
    p.add_argument("--rate", type=real(0.01, 1e6), default=1.0, metavar="R",
                   help="with --live: R times faster than real time (default 1)")

    def run(args):
        guard(args, inputs=[], outputs={"OUT": args.out})
        if args.live and args.marks:
            raise InputError("not written live (simulate the session with marks without --live)", field="--marks")
        move = parse_move(args.move)
        extra = {}
        if args.marks:
            from ..simulate.marks import MARKS_OVERRIDES
            extra = MARKS_OVERRIDES
        try:
            if args.live:
                import sys

                from ..simulate.live import simulate_live
                simulate_live(args.out, rate=args.rate, preset=args.preset, seed=args.seed, overwrite=args.force,
                              echo=sys.stdout, move=move, state_diameter=args.state_diameter)
            else:
                from ..simulate import simulate_session
                simulate_session(args.out, preset=args.preset, seed=args.seed, overwrite=args.force, move=move,
                                 state_diameter=args.state_diameter, **extra)
        except InputError as err:
            if err.field == "move":            # the library's keyword, named as the user typed it
                raise InputError(err.message, file=err.file, field="--move") from None
            raise
        print(f"wrote simulated session {args.out}" + (" live" if args.live else ""))
    p.set_defaults(func=run)
