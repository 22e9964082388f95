"""``boresight plan``: the pre-test planning of one camera or a pod, and what a recorded session's own targets
are worth (``--as-recorded``). The command line's inputs become :func:`boresight.planning.single.plan`'s
keywords in :mod:`boresight.cli.plan_inputs` (``--camera`` values, a ``--session``'s cameras and error sizes,
the precedence option > session > default); the text is :mod:`boresight.cli.plan_text`'s. The planner (numpy,
scipy, pandas) is imported when the command runs, so that ``--help`` stays fast."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError
from ..formats.session_spec import ErrorSpec
from .common import deprecated_alias, guard, output_argument, report_error, session_folder
from .numbers import FOV_DEG, IFOV_DEG, integer, number_list, real, spec_number

__all__ = ["add_parser", "run", "MAX_CELLS", "MAX_MC_TRIALS", "MAX_POSTERIOR_STEPS"]

MAX_CELLS = 200                 # --distances x --points: each cell is one error-model prediction
MAX_MC_TRIALS = 100_000         # --mc-trials, at each checked value of the report's sweeps
MAX_POSTERIOR_STEPS = 100_000   # --posterior-steps, at three distances
# the options' numbers (boresight.cli.numbers), within boresight.planning.single.LIMITS (a test checks it)
DISTANCE_M = real(0.1, 1000, unit="m")
POINTS = integer(3, 1000, unit="points")
MM = real(0, 1000, unit="mm")
DEG = real(0, 10, unit="deg")


def add_parser(sub):
    p = sub.add_parser("plan", help="pre-test planning: FOV/IFOV table, target distance, predicted sigma, pod layout",
                       description="One camera (--fov-deg, --ifov-deg) or a pod (--session or --camera ...): the "
                                   "pod gets one set of target positions for all its cameras, each camera's and "
                                   "each pair's predicted 1-sigma. Error sizes given here win over the session's "
                                   "[errors]. Bounds of every option: boresight.planning.single.LIMITS.")
    _what_arguments(p.add_argument_group("what to plan for"))
    _error_arguments(p.add_argument_group("error sizes (given here they win over the session's)"))
    _output_arguments(p)
    p.set_defaults(func=run)


def _what_arguments(p) -> None:
    """The camera or pod planned for, and the layout."""
    p.add_argument("--fov-deg", nargs=2, type=FOV_DEG, metavar=("H", "V"), help="field of view (one camera)")
    p.add_argument("--ifov-deg", type=IFOV_DEG, help="instantaneous field of view, one pixel (one camera)")
    p.add_argument("--session", metavar="SESSION_OR_TOML",
                   help="plan for the pod of this session folder or session.toml: every camera's intrinsics and "
                        "nominal_ypr_deg (a recorded session without it: its solve), [errors], the target's and "
                        "each camera's .pos sd when recorded, [quality] min_points, [solve] weights (nothing else "
                        "need exist yet)")
    p.add_argument("--as-recorded", action="store_true",
                   help="with --session of a recorded session: predict each camera's 1-sigma for the session's "
                        "own recorded targets (JSON pod.cameras[].sigma_deg)")
    p.add_argument("--camera", nargs="+", action="append", metavar="ID H V IFOV [YAW PITCH ROLL]",
                   help="a camera of the pod given here (repeat per camera): id, FOV H V, IFOV, nominal mounting (deg)")
    p.add_argument("--min-points", type=integer(2, 1000, unit="points"),
                   help="points each pod camera needs (default [quality] min_points, 3)")
    p.add_argument("--layout-distance-m", type=DISTANCE_M,
                   help="distance of the pod's target positions along each camera's axis (default: recommended)")
    p.add_argument("--distances", type=number_list(DISTANCE_M, 100), default="2,4,5,10,20",
                   help="target distances in m, comma-separated")
    p.add_argument("--points", type=number_list(POINTS, 50), default="15",
                   help="number(s) of target points, comma-separated")
    p.add_argument("--spread", type=real(0.01, 1), default=0.8, help="fraction of the FOV covered by the grid")
    p.add_argument("--weights", choices=("error-model", "equal"),
                   help="the estimator planned for, as [solve] weights (default the --session's, error-model)")
    p.add_argument("--required-yaw-sigma-deg", type=real(1e-4, 90, unit="deg"),
                   help="say how many sessions on different headings reach this yaw 1-sigma (deg)")
    p.add_argument("--floor-m", type=real(0.01, 50, unit="m"), metavar="D",
                   help="the hangar: the floor D m below the reference camera (default session.toml [hangar], 1.5)")
    p.add_argument("--target-height-m", nargs=2, type=real(0, 50, unit="m"), metavar=("LO", "HI"),
                   help="the hangar: heights above the floor the target's stands reach (default [hangar], 0.3 3.0)")
    p.add_argument("--room-m", type=real(2, 1000, unit="m"), metavar="X",
                   help="the hangar: free distance ahead of the cameras (default [hangar], 20); the pod's distance "
                        "is chosen within it by the predicted sigma")
    deprecated_alias(p, "--target-sigma-deg", "--required-yaw-sigma-deg", type=real(1e-4, 90, unit="deg"))


def _error_arguments(p) -> None:
    """The error sizes (defaults: the session's [errors] and .pos sd, else ErrorSpec's)."""
    p.add_argument("--gps-sigma-mm", nargs="+", type=MM, metavar=("H", "V"),
                   help="RTK rms, constant part (mm): horizontal [vertical] (RTK vertical is typically 1.5-2x); "
                        "required unless the --session gives [errors] target_sigma_m or the target's .pos")
    p.add_argument("--gps-ppm", type=real(0, 1000, unit="ppm"), default=0.0,
                   help="RTK rms, part proportional to the baseline (ppm, default 0)")
    p.add_argument("--baseline-m", type=real(0, 100_000, unit="m"), default=10.0,
                   help="RTK base to target (default 10 m)")
    p.add_argument("--ahrs-bias-sigma-deg", nargs="+", type=spec_number(ErrorSpec, "ahrs_bias_sigma_deg"),
                   metavar="DEG", help="AHRS absolute attitude error (bias): one value or yaw pitch roll (default "
                                       "[errors] ahrs_bias_sigma_deg, 0.1)")
    deprecated_alias(p, "--ahrs-sigma-deg", "--ahrs-bias-sigma-deg", nargs="+",
                     type=spec_number(ErrorSpec, "ahrs_bias_sigma_deg"))
    p.add_argument("--ahrs-noise-sigma-deg", nargs="+", type=DEG, metavar="DEG",
                   help="AHRS noise of a window's mean angles (per-sample sd / sqrt(samples per window)): one value "
                        "or yaw pitch roll (default: a recorded --session's median window, else 0)")
    p.add_argument("--pixel-sigma-px", type=spec_number(ErrorSpec, "pixel_sigma_px"),
                   help="target pixel extraction error (default [errors] pixel_sigma_px, 0.2)")
    p.add_argument("--camera-sigma-mm", nargs="+", type=MM, metavar=("H", "V"),
                   help="camera position survey error, horizontal [vertical] (mm; default [errors] camera_sigma_m, "
                        "else each camera's .pos sd, else the GPS rms)")
    p.add_argument("--declination-sigma-deg", type=spec_number(ErrorSpec, "declination_sigma_deg"),
                   help="declination error (default [errors], 0)")


def _output_arguments(p) -> None:
    """The outputs, and the work of the report's checks."""
    p.add_argument("--mc-trials", type=integer(0, MAX_MC_TRIALS, unit="trials"), default=2000,
                   help="report: Monte Carlo trials at each checked value of the sweeps (default 2000, 0 = off)")
    p.add_argument("--posterior-steps", type=integer(100, MAX_POSTERIOR_STEPS, unit="steps", off=0), default=1000,
                   help="report: emcee steps of the posterior at three distances (default 1000, 0 = off)")
    output_argument(p, "--json", kind="file", metavar="FILE", help="write the plan JSON here")
    output_argument(p, "--report", kind="folder", metavar="DIR",
                    help="also write the planning report DIR/planning.html (+ the executed notebook)")


def run(args) -> None:
    """Plan (or predict as recorded), print, write the JSON and the report."""
    import json

    guard(args, inputs=[session_folder(args.session)], outputs={"--json": args.json, "--report": args.report})
    if args.report:
        from ..formats.paths import check_folder_output
        check_folder_output(args.report, command="plan", force=True, option="--report", force_flag=None)
    from ..formats.output import atomic_write_text
    from ..planning.recorded import is_recorded, predict_recorded
    from ..planning.single import plan
    from .plan_inputs import plan_parameters
    from .plan_text import format_plan

    for name, values in (("--gps-sigma-mm", args.gps_sigma_mm), ("--camera-sigma-mm", args.camera_sigma_mm)):
        if values is not None and len(values) > 2:
            raise InputError(f"give one value (both axes) or two (horizontal vertical), got {len(values)}",
                             field=name)
    distances, points = args.distances, args.points         # lists: boresight.cli.numbers.number_list
    _check_work(args, distances, points)
    if args.as_recorded and args.session is None:
        raise InputError("predicts for a recorded session: give --session", field="--as-recorded")
    if args.as_recorded and args.required_yaw_sigma_deg is not None:
        raise InputError("the headings are planned for a layout: give --required-yaw-sigma-deg without "
                         "--as-recorded", field="--required-yaw-sigma-deg")
    if args.as_recorded and not is_recorded(args.session):
        raise InputError("the session has no recorded data yet (acquisitions, the target's and each camera's GNSS "
                         "file): plan it without --as-recorded", file=args.session, field="--as-recorded")
    params = plan_parameters(
        fov_deg=args.fov_deg, ifov_deg=args.ifov_deg, session=args.session, cameras=args.camera,
        min_points=args.min_points, gps_sigma_mm=args.gps_sigma_mm, gps_ppm=args.gps_ppm,
        ahrs_bias_sigma_deg=args.ahrs_bias_sigma_deg, pixel_sigma_px=args.pixel_sigma_px,
        declination_sigma_deg=args.declination_sigma_deg, camera_sigma_mm=args.camera_sigma_mm,
        baseline_m=args.baseline_m, distances_m=distances, points=points, spread=args.spread,
        ahrs_noise_sigma_deg=args.ahrs_noise_sigma_deg, weights=args.weights,
        layout_distance_m=args.layout_distance_m, required_yaw_sigma_deg=args.required_yaw_sigma_deg,
        floor_m=args.floor_m, target_height_m=args.target_height_m, room_m=args.room_m,
        mc_trials=args.mc_trials, posterior_steps=args.posterior_steps)
    pod = args.fov_deg is None and args.ifov_deg is None
    option = "--session" if args.session is not None else "--camera"
    if args.as_recorded:                 # the recorded targets, not a planned layout
        result = _plan(plan, {**params, "cameras": None}, pod=pod, option=option)
        result["pod"] = predict_recorded(args.session, weights=args.weights,
                                         nominal={c["id"]: c["nominal_ypr_deg"] for c in params["cameras"]})
    else:
        result = _plan(plan, params, pod=pod, option=option)       # the inputs are checked there, once
    print(format_plan(result))
    if args.json:
        atomic_write_text(args.json, json.dumps(result, indent=2) + "\n")
    if args.report:
        from ..reports.planning_report import run_planning_report  # papermill, nbconvert: only when asked
        from ..reports.runner import ReportError
        try:
            run_planning_report(args.report, params, session=_session_name(args.session))
            print(f"wrote {Path(args.report) / 'planning.html'}")                 # as given, like --json
        except ReportError as err:
            raise report_error(args, err) from None
        from ..formats.paths import write_marker
        write_marker(args.report, command="plan")


def _session_name(session) -> str | None:
    """``--session``'s name (session.toml ``name``, else its folder's), for the planning page's title."""
    if session is None:
        return None
    import tomllib

    toml = Path(session) if Path(session).suffix == ".toml" else Path(session) / "session.toml"
    with open(toml, "rb") as f:
        name = tomllib.load(f).get("name")
    return str(name) if name else toml.resolve().parent.name


def _check_work(args, distances, points) -> None:
    """The work of a plan bounded before it starts (InputError naming the option as typed)."""
    cells = len(distances) * len(points)
    if cells > MAX_CELLS:
        raise InputError(f"{len(distances)} distances x {len(points)} point counts = {cells} cells: at most "
                         f"{MAX_CELLS}", field="--distances x --points")


def _plan(plan, params, *, pod: bool, option: str):
    """``plan(**params)``, the inputs checked there once; the FOV and IFOV of a pod (its widest camera) are
    named for the option that gave them (--session, --camera), not for --fov-deg/--ifov-deg."""
    from ..planning.single import LIMITS
    from .plan_inputs import option_of

    try:
        return plan(**params)
    except InputError as err:
        name = (err.field or "").partition("[")[0]
        if err.file is not None or (name not in LIMITS and name not in ("weights", "cameras")):
            raise
        field = option_of(err.field)
        if pod and field in ("--fov-deg", "--ifov-deg"):
            what = "FOV" if field == "--fov-deg" else "IFOV"
            raise InputError(f"the widest camera's {what} {err.message}", field=option) from None
        raise InputError(err.message, line=err.line, field=field) from None

