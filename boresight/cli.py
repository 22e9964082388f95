"""Command line: ``boresight simulate|solve|report|batch|compare|combine|plan|calibrate-intrinsics|import-rosbag|
export``.

Each sub-command is registered by an ``_add_<name>(subparsers)`` function that sets ``func``.
Bad input (``InputError``) and refused solves (``SolveError``) print one line on stderr and exit 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import InputError, SolveError

__all__ = ["main", "build_parser", "format_table"]


def _add_simulate(sub):
    p = sub.add_parser("simulate", help="write a simulated session folder with a known truth")
    p.add_argument("out", help="output session folder")
    from .simulate.config import PRESET_HELP
    p.add_argument("--preset", default="paper",
                   help="simulation preset (boresight.simulate.PRESETS): "
                        + "; ".join(f"{k} = {v}" for k, v in PRESET_HELP.items()))
    p.add_argument("--seed", type=int, default=0, help="random seed of every error drawn (default 0)")
    p.add_argument("--force", action="store_true", help="overwrite an existing folder")

    def run(args):
        from .simulate import simulate_session
        simulate_session(args.out, preset=args.preset, seed=args.seed, overwrite=args.force)
        print(f"wrote simulated session {args.out}")
    p.set_defaults(func=run)


def _add_solve(sub):
    from .estimate.verdict import cli_arguments
    p = sub.add_parser("solve", help="solve a session: each camera's rotation with respect to the body frame")
    p.add_argument("session", help="session folder")
    p.add_argument("--json", metavar="FILE", help="write the result JSON here")
    p.add_argument("--mc", type=int, default=0, metavar="N",
                   help="also run an N-trial Monte Carlo of the whole procedure (mc_sigma_deg)")
    p.add_argument("--seed", type=int, default=0, help="Monte Carlo seed")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--weights", choices=("error-model", "equal"),
                   help="the estimator: error-model (generalised least squares with each point's modelled "
                        "covariance) or equal (the paper's q-method); default: the session's [solve] weights")
    p.add_argument("--estimate-position", nargs="?", const="true", choices=("true", "false", "auto"),
                   help="estimate each camera's position with its rotation (6-DoF, the survey as prior); "
                        "auto: when the targets span two distances; default: the session's [solve] estimate_position")
    p.add_argument("--posterior", action="store_true",
                   help="also sample each camera's posterior with emcee (result.json cameras[].posterior)")
    p.add_argument("--posterior-steps", type=int, default=5000, metavar="N",
                   help="emcee steps per camera with --posterior (default 5000, about 50 autocorrelation times)")
    for flag, kw in cli_arguments():
        p.add_argument(flag, **kw)

    def run(args):
        from .estimate.pipeline import solve_session, write_result
        from .estimate.verdict import cli_overrides, override_requirements, with_requirements
        from .formats.session_spec import RequirementsSpec
        if not 0 <= args.mc <= 10_000_000:
            raise InputError(f"{args.mc}: expected 0 to 10000000 trials", field="--mc")
        if not 100 <= args.posterior_steps <= 1_000_000:
            raise InputError(f"{args.posterior_steps}: expected 100 to 1000000 steps", field="--posterior-steps")
        overrides = cli_overrides(args)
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
    p.set_defaults(func=run)


def _add_plan(sub):
    p = sub.add_parser("plan", help="pre-test planning: FOV/IFOV table, target distance, predicted sigma, pod layout",
                       description="One camera (--fov-deg, --ifov-deg) or a pod (--session or --camera ...): the "
                                   "pod gets one set of target positions for all its cameras, each camera's and "
                                   "each pair's predicted 1-sigma. Error sizes given here win over the session's "
                                   "[errors]. Bounds of every option: boresight.planning.LIMITS.")
    p.add_argument("--fov-deg", nargs=2, type=float, metavar=("H", "V"), help="field of view (one camera)")
    p.add_argument("--ifov-deg", type=float, help="instantaneous field of view, one pixel (one camera)")
    p.add_argument("--session", metavar="SESSION_OR_TOML",
                   help="plan for the pod of this session folder or session.toml: every camera's intrinsics and "
                        "nominal_ypr_deg, [errors], [quality] min_points (nothing else need exist yet)")
    p.add_argument("--camera", nargs="+", action="append", metavar="ID H V IFOV [YAW PITCH ROLL]",
                   help="a camera of the pod given here (repeat per camera): id, FOV H V, IFOV, nominal mounting (deg)")
    p.add_argument("--min-points", type=int, help="points each pod camera needs (default [quality] min_points, 3)")
    p.add_argument("--layout-distance-m", type=float,
                   help="distance of the pod's target positions along each camera's axis (default: recommended)")
    p.add_argument("--gps-sigma-mm", nargs="+", type=float, metavar=("H", "V"),
                   help="RTK rms, constant part (mm): horizontal [vertical] (RTK vertical is typically 1.5-2x); "
                        "required unless the --session gives [errors] target_sigma_m")
    p.add_argument("--gps-ppm", type=float, default=0.0,
                   help="RTK rms, part proportional to the baseline (ppm, default 0)")
    p.add_argument("--baseline-m", type=float, default=10.0, help="RTK base to target (default 10 m)")
    p.add_argument("--distances", default="2,4,5,10,20", help="target distances in m, comma-separated")
    p.add_argument("--points", default="15", help="number(s) of target points, comma-separated")
    p.add_argument("--ahrs-sigma-deg", nargs="+", type=float, metavar="DEG",
                   help="AHRS absolute attitude error (bias): one value or yaw pitch roll (default [errors], 0.1)")
    p.add_argument("--ahrs-noise-sigma-deg", nargs="+", type=float, default=[0.0], metavar="DEG",
                   help="AHRS noise of a window's mean angles (per-sample sd / sqrt(samples per window)): one value "
                        "or yaw pitch roll (default 0)")
    p.add_argument("--pixel-sigma-px", type=float, help="target pixel extraction error (default [errors], 0.5)")
    p.add_argument("--camera-sigma-mm", nargs="+", type=float, metavar=("H", "V"),
                   help="camera position survey error, horizontal [vertical] (mm; default [errors] camera_sigma_m, "
                        "else the GPS rms)")
    p.add_argument("--declination-sigma-deg", type=float, help="declination error (default [errors], 0)")
    p.add_argument("--spread", type=float, default=0.8, help="fraction of the FOV covered by the grid")
    p.add_argument("--weights", choices=("error-model", "equal"), default="error-model",
                   help="the estimator planned for, as [solve] weights (default error-model)")
    p.add_argument("--target-sigma-deg", type=float,
                   help="say how many sessions on different headings reach this yaw 1-sigma (deg)")
    p.add_argument("--mc-trials", type=int, default=2000,
                   help="report: Monte Carlo trials at each checked value of the sweeps (default 2000, 0 = off)")
    p.add_argument("--posterior-steps", type=int, default=1000,
                   help="report: emcee steps of the posterior at three distances (default 1000, 0 = off)")
    p.add_argument("--json", metavar="FILE", help="write the plan JSON here")
    p.add_argument("--report", metavar="DIR",
                   help="also write the planning report DIR/planning.html (+ the executed notebook)")

    def run(args):
        import json

        from .planning import format_plan, plan
        from .planning_pod import plan_parameters

        def numbers(text, field, kind=float):
            try:
                return [kind(v) for v in text.split(",") if v.strip()]
            except ValueError:
                raise InputError(f"expected comma-separated numbers, got {text!r}", field=field) from None

        for name, values in (("--gps-sigma-mm", args.gps_sigma_mm), ("--camera-sigma-mm", args.camera_sigma_mm)):
            if values is not None and len(values) > 2:
                raise InputError(f"give one value (both axes) or two (horizontal vertical), got {len(values)}",
                                 field=name)
        if args.min_points is not None and args.min_points < 2:
            raise InputError(f"{args.min_points}: expected a whole number >= 2", field="--min-points")
        params = plan_parameters(
            fov_deg=args.fov_deg, ifov_deg=args.ifov_deg, session=args.session, cameras=args.camera,
            min_points=args.min_points, gps_sigma_mm=args.gps_sigma_mm, gps_ppm=args.gps_ppm,
            ahrs_sigma_deg=args.ahrs_sigma_deg, pixel_sigma_px=args.pixel_sigma_px,
            declination_sigma_deg=args.declination_sigma_deg, camera_sigma_mm=args.camera_sigma_mm,
            baseline_m=args.baseline_m, distances_m=numbers(args.distances, "--distances"),
            points=numbers(args.points, "--points", int), spread=args.spread,
            ahrs_noise_sigma_deg=list(args.ahrs_noise_sigma_deg), weights=args.weights,
            layout_distance_m=args.layout_distance_m, target_sigma_deg=args.target_sigma_deg,
            mc_trials=args.mc_trials, posterior_steps=args.posterior_steps)
        result = plan(**params, option_names=True)       # the inputs are checked here, once
        print(format_plan(result))
        if args.json:
            from .formats.output import atomic_write_text
            atomic_write_text(args.json, json.dumps(result, indent=2) + "\n")
        if args.report:
            from .reports.planning_report import run_planning_report
            from .reports.runner import ReportError
            try:
                print(f"wrote {run_planning_report(args.report, params)}")
            except ReportError as err:
                raise _report_error(args, err) from None
    p.set_defaults(func=run)


def _report_error(args, err) -> SystemExit:
    print(f"boresight {args.command}: error: {err}", file=sys.stderr)
    return SystemExit(2)


def _add_report(sub):
    from .estimate.verdict import cli_arguments
    p = sub.add_parser("report", help="execute the report notebook on a session: report.html + result.json",
                       description="Exit code 0 when the report is written, 2 on bad input or a failed "
                                   "notebook cell (nothing is written then).")
    p.add_argument("session", help="session folder")
    p.add_argument("--out", help="output folder (default: reports/<session folder name>/)")
    p.add_argument("--mc", type=int, default=2000, metavar="N", help="Monte Carlo trials (default 2000; 0 = off)")
    p.add_argument("--posterior-steps", type=int, default=1500, metavar="N",
                   help="emcee steps of the posterior section (default 1500; 0 = off)")
    p.add_argument("--lever-arm-m", type=float, default=1.0,
                   help="camera-AHRS separation for the parallax figure (m, default 1; not in the session)")
    p.add_argument("--pdf", action="store_true",
                   help="also print the page to report.pdf with a headless Chromium (chromium, chromium-browser, "
                        "google-chrome or $BORESIGHT_CHROMIUM)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--posterior", action="store_true",
                   help="the solve samples each camera's posterior (result.json cameras[].posterior) and the report "
                        "shows its intervals instead of sampling its own (no corner plots)")
    for flag, kw in cli_arguments():
        p.add_argument(flag, **kw)

    def run(args):
        from .estimate.verdict import cli_overrides
        from .formats.paths import check_output_path
        from .reports.runner import ReportError
        from .reports.session_report import run_report
        if args.pdf:
            from .reports.pdf import find_chromium
            if find_chromium() is None:
                raise InputError("no Chromium found (looked for chromium, chromium-browser, google-chrome and "
                                 "$BORESIGHT_CHROMIUM): install one or print report.html from a browser",
                                 field="--pdf")
        out = Path(args.out) if args.out else Path("reports") / Path(args.session).resolve().name
        session_dir = Path(args.session).parent if Path(args.session).is_file() else Path(args.session)
        check_output_path(out, inputs=[], input_dirs=[session_dir], what="--out")   # never over the session
        try:
            run_report(args.session, out, mc_trials=args.mc, posterior_steps=args.posterior_steps,
                       lever_arm_m=args.lever_arm_m, requirements=cli_overrides(args), progress=not args.quiet,
                       solve_posterior=args.posterior)
        except ReportError as err:
            raise _report_error(args, err) from None
        print(f"wrote {out / 'report.html'}")
        if args.pdf:
            from .reports.pdf import print_pdf
            try:
                print(f"wrote {print_pdf(out / 'report.html', out / 'report.pdf')}")
            except ReportError as err:
                raise _report_error(args, err) from None
    p.set_defaults(func=run)


def _add_batch(sub):
    p = sub.add_parser("batch", help="report many sessions in parallel and compare them in index.html",
                       description="Reports every session into OUT/<name>/ and writes OUT/index.html: sessions "
                                   "in date order, each camera's change from the previous session tested "
                                   "(moved: p < 0.01). Exit code 0 when every session was reported, 1 when "
                                   "some failed (each is one row of index.html with its reason, and one line "
                                   "on stderr), 2 on bad input (e.g. an unwritable OUT).")
    p.add_argument("sessions", nargs="+", help="session folders")
    p.add_argument("--out", required=True, help="output folder: one sub-folder per session and index.html")
    p.add_argument("--jobs", type=int, default=None, help="parallel processes (default: CPUs)")
    p.add_argument("--mc", type=int, default=2000, metavar="N", help="Monte Carlo trials (default 2000; 0 = off)")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")

    def run(args):
        from .formats.paths import check_output_path
        from .reports.batch import run_batch
        if args.jobs is not None and not 1 <= args.jobs <= 256:
            raise InputError(f"{args.jobs}: expected 1 to 256 processes", field="--jobs")
        check_output_path(args.out, inputs=[], input_dirs=[Path(s) for s in args.sessions], what="--out")
        rows = run_batch(args.sessions, args.out, jobs=args.jobs, mc_trials=args.mc, progress=not args.quiet)
        failed = [r for r in rows if not r["ok"]]
        for r in failed:
            print(f"boresight batch: {r['name']}: {r['error']}", file=sys.stderr)
        print(f"wrote {Path(args.out) / 'index.html'} ({len(rows) - len(failed)} of {len(rows)} sessions reported)")
        if failed:
            raise SystemExit(1)
    p.set_defaults(func=run)


def _add_compare(sub):
    p = sub.add_parser("compare", help="has a camera moved? compare two sessions camera by camera",
                       description="OLD and NEW are session folders (solved first) or result.json files (or "
                                   "report folders holding one). Per camera in both: NEW - OLD per angle, its "
                                   "1-sigma from the two covariances added, z, and a chi-square test of the "
                                   "three angles (3 dof): moved when p < alpha. Exit code 0, 2 on bad input.")
    p.add_argument("old", help="the earlier session folder or result.json")
    p.add_argument("new", help="the later session folder or result.json")
    p.add_argument("--json", metavar="FILE", help="write the comparison (schema boresight.compare/1) here")
    p.add_argument("--alpha", type=float, default=0.01,
                   help="false-alarm probability of the test for an unmoved camera (default 0.01)")

    def run(args):
        import json

        from .estimate.compare import compare_results, format_compare, load_result
        from .formats.output import atomic_write_text
        cmp = compare_results(load_result(args.old), load_result(args.new), alpha=args.alpha,
                              old_name=str(args.old), new_name=str(args.new))
        print(format_compare(cmp))
        if args.json:
            atomic_write_text(args.json, json.dumps(cmp, indent=1, allow_nan=False) + "\n")
    p.set_defaults(func=run)


def _add_combine(sub):
    p = sub.add_parser("combine", help="one estimate per camera from several sessions (e.g. different headings)",
                       description="S are session folders (solved first) or result.json files (or report folders "
                                   "holding one). Per camera in every session: the inverse-covariance-weighted mean "
                                   "of the rotations (in the tangent space of the rotation), its covariance, and a "
                                   "chi-square test of the sessions' deviations from it (3 (K - 1) dof): consistent "
                                   "when p >= alpha. Independent sessions share no common-mode error, but a "
                                   "constant AHRS bias in the body frame repeats unless the aircraft is re-levelled "
                                   "and re-headed. Exit code 0, 2 on bad input.")
    p.add_argument("sessions", nargs="+", metavar="S", help="session folders or result.json files (two or more)")
    p.add_argument("--json", metavar="FILE", help="write the combination (schema boresight.combine/1) here")
    p.add_argument("--alpha", type=float, default=0.01,
                   help="false-alarm probability of the consistency test (default 0.01)")

    def run(args):
        import json

        from .estimate.combine import combine_results, format_combine
        from .estimate.compare import load_result
        from .formats.output import atomic_write_text
        if not 0.0 < args.alpha < 1.0:
            raise InputError(f"must be in (0, 1), got {args.alpha:g}", field="--alpha")
        if len(args.sessions) < 2:
            raise InputError(f"give at least two sessions to combine, got {len(args.sessions)}", field="S")
        cmb = combine_results([load_result(s) for s in args.sessions], alpha=args.alpha,
                              names=[str(s) for s in args.sessions])
        print(format_combine(cmb))
        if args.json:
            atomic_write_text(args.json, json.dumps(cmb, indent=1, allow_nan=False) + "\n")
    p.set_defaults(func=run)


def _add_calibrate_intrinsics(sub):
    p = sub.add_parser("calibrate-intrinsics", help="calibrate a camera's intrinsics from planar-pattern images")
    p.add_argument("images", nargs="+", help="images of the pattern")
    p.add_argument("--pattern", required=True, choices=("chessboard", "charuco", "circles", "acircles"))
    p.add_argument("--cols", type=int, required=True,
                   help="inner corners (chessboard), squares (charuco) or circles per row")
    p.add_argument("--rows", type=int, required=True)
    p.add_argument("--spacing-mm", type=float, required=True, help="square size or circle spacing (mm)")
    p.add_argument("--marker-mm", type=float, help="ChArUco marker size (default 0.75 of the square)")
    p.add_argument("--aruco-dict", default="DICT_5X5_100", help="ChArUco dictionary (default DICT_5X5_100)")
    p.add_argument("--fix-aspect-ratio", action="store_true")
    p.add_argument("--fix-principal-point", action="store_true")
    p.add_argument("--zero-tangent", action="store_true")
    p.add_argument("--fix-k3", action="store_true")
    p.add_argument("--out", required=True, help="output intrinsics YAML, e.g. intrinsics/CAM.yaml")

    def run(args):
        from .formats.paths import check_output_path
        from .image.calibrate import calibrate_intrinsics, write_calibration
        check_output_path(args.out, inputs=args.images, what="--out")      # before any work: never an input
        res = calibrate_intrinsics(args.images, args.pattern, args.cols, args.rows, args.spacing_mm,
                                   fix_aspect_ratio=args.fix_aspect_ratio,
                                   fix_principal_point=args.fix_principal_point, zero_tangent=args.zero_tangent,
                                   fix_k3=args.fix_k3, marker_mm=args.marker_mm, aruco_dict=args.aruco_dict)
        for path, reason in res.rejected:
            print(f"not used: {path}: {reason}")
        write_calibration(args.out, res, description=f"{args.pattern} {args.cols}x{args.rows} {args.spacing_mm} mm")
        K, s = res.intrinsics.K, res.sigma
        print(f"{len(res.used)} of {len(args.images)} images used; rms reprojection error {res.rms_px:.3f} px")
        print(f"fx {K[0, 0]:.2f} +- {s['fx']:.2f}  fy {K[1, 1]:.2f} +- {s['fy']:.2f}  "
              f"cx {K[0, 2]:.2f} +- {s['cx']:.2f}  cy {K[1, 2]:.2f} +- {s['cy']:.2f} px")
        print("k1 k2 p1 p2 k3 " + " ".join(f"{d:.5f}" for d in res.intrinsics.dist))
        print(f"wrote {args.out}")
    p.set_defaults(func=run)


def format_table(sol) -> str:
    """The per-camera table printed by ``boresight solve``: angles, rms, 1-sigma (analytic, and Monte Carlo
    beside it when run), warnings, rejections, and the verdict against the requirements."""
    import numpy as np

    from .estimate.serialise import result_dict
    from .estimate.verdict import failed_checks_text

    head = f"{'camera':<10} {'n used':>6} {'yaw':>9} {'pitch':>9} {'roll':>9} {'rms':>7}"
    sig = any(c.uncertainty is not None for c in sol.cameras.values())
    mc = max((c.uncertainty.mc_trials or 0 for c in sol.cameras.values() if c.uncertainty is not None), default=0)
    if sig:
        head += f"   {'1-sigma yaw/pitch/roll':>23}"
    if mc:
        head += f"   {f'MC 1-sigma ({mc} trials)':>23}"
    lines = [f"session {sol.session.name}: camera rotation w.r.t. the AHRS body frame (deg, 3-2-1)", head]
    acq_used = dict(zip(sol.acquisitions["id"], sol.acquisitions["used"]))
    for c in sol.cameras.values():
        line = (f"{c.id:<10} {c.n_used:>6} {c.ypr_deg[0]:>9.3f} {c.ypr_deg[1]:>9.3f} {c.ypr_deg[2]:>9.3f} "
                f"{c.rms_deg:>7.3f}")
        if c.uncertainty is not None:
            s = c.uncertainty.sigma_deg
            line += f"   {s['yaw']:>7.3f} {s['pitch']:>7.3f} {s['roll']:>7.3f}"
            if c.uncertainty.mc_trials and c.uncertainty.mc_sigma_deg:
                m = c.uncertainty.mc_sigma_deg
                line += f"   {m['yaw']:>7.3f} {m['pitch']:>7.3f} {m['roll']:>7.3f}"
        lines.append(line)
        pos = c.uncertainty.position if c.uncertainty is not None else None
        if pos:
            off, sd = pos["offset_body_m"], pos["sigma_body_m"]
            s0 = pos["sigma_deg_without_position"]
            lines.append(f"  position estimated: {1000 * off[0]:+.1f} {1000 * off[1]:+.1f} {1000 * off[2]:+.1f} mm "
                         "from the "
                         f"survey (body x y z, 1-sigma {1000 * sd[0]:.1f} {1000 * sd[1]:.1f} {1000 * sd[2]:.1f}); "
                         f"1-sigma without it {s0['yaw']:.3f} {s0['pitch']:.3f} {s0['roll']:.3f}")
        for w in c.warnings:
            lines.append(f"  warning: {w}")
        for p in c.points[~c.points["used"].astype(bool)].itertuples():
            if acq_used.get(p.acquisition, True):  # rejected acquisitions are listed below
                lines.append(f"  point {p.acquisition} not used: {p.reason}")
    n_rej = int((~sol.acquisitions["used"].astype(bool)).sum())
    if n_rej:
        lines.append(f"{n_rej} acquisition{'s' if n_rej != 1 else ''} rejected:")
        for a in sol.acquisitions[~sol.acquisitions["used"].astype(bool)].itertuples():
            lines.append(f"  {a.id}: {a.reason}")
    if sol.pod is not None and sol.pod.relative:
        lines.append("relative rotations M_to_from = M_to_body M_from_body^T (deg, 3-2-1; common errors cancel):")
        for r in sol.pod.relative:
            sd = np.sqrt(np.diag(r.covariance_deg2))
            ypr = r.ypr_deg
            lines.append(f"  {r.from_id + ' -> ' + r.to_id:<20} {ypr[0]:>9.3f} {ypr[1]:>9.3f} {ypr[2]:>9.3f}"
                         f"   {sd[0]:>7.3f} {sd[1]:>7.3f} {sd[2]:>7.3f}")
    data = result_dict(sol)
    verdict = data["verdict"]
    if verdict["pass"] is None:
        lines.append("verdict: no requirement stated (session.toml [requirements] or --require-*)")
    else:
        lines.append(f"verdict: {'PASS' if verdict['pass'] else 'FAIL'}")
        for c in data["cameras"]:
            v = c["verdict"]
            lines.append(f"  {c['id']:<10} {'PASS' if v['pass'] else 'FAIL: ' + failed_checks_text(v)}")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="boresight", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (_add_simulate, _add_solve, _add_plan, _add_report, _add_batch, _add_compare, _add_combine,
                _add_calibrate_intrinsics):
        add(sub)
    from .formats import exports, rosbag
    rosbag.add_parser(sub)
    exports.add_parser(sub)
    return parser


def main(argv=None) -> int:
    import warnings

    args = build_parser().parse_args(argv)
    with warnings.catch_warnings():
        # the library's own warnings (NMEA precision, JPEG frames, export limits) as one line each; numerical
        # RuntimeWarnings of numpy are not for the user's terminal (a real failure raises)
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.showwarning = lambda msg, cat, *a, **k: print(f"boresight {args.command}: warning: {msg}",
                                                               file=sys.stderr)
        return _run(args)


def _run(args) -> int:
    try:
        args.func(args)
    except (InputError, SolveError) as err:
        print(f"boresight {args.command}: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # a file that cannot be written (permissions, full disk): no traceback
        where = f"{err.filename}: " if err.filename else ""
        print(f"boresight {args.command}: error: {where}{err.strerror or err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"boresight {args.command}: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
