"""Session -> acquisition windows -> target identification -> alignment -> uncertainty -> result.

The steps are the paper's section 2, one module each:

1. :mod:`~boresight.estimate.windows`: per acquisition window the static AHRS attitude (heading true)
   and the fixed RTK target position, with the quality gates;
2. :mod:`~boresight.estimate.identify`: the target's pixel in each image of each camera (or the pixel
   picked by hand in ``pixels.csv``), the cameras of fewest pixels first: without ``[target] diameter_m``
   the size their chosen discs measure sizes the next cameras' searches (the same target);
3. :mod:`~boresight.estimate.align`: Davenport's q-method, the outlier test, the geometry and
   plausibility checks, the residuals;
4. :mod:`~boresight.estimate.uncertainty`: the error budget (:mod:`~boresight.estimate.error_model`).

Nothing is dropped silently: every acquisition and every point stays in the result with ``used`` and its
reasons. :mod:`~boresight.estimate.serialise` writes result.json.
"""

from __future__ import annotations

import os
from dataclasses import replace

import cv2
import numpy as np
from threadpoolctl import threadpool_limits

from ..errors import InputError, SolveError, quoted
from ..formats.session import CameraSpec, Session, load_session
from ..geometry.attitude import ANGLES, M321
from ..geometry.geodesy import M_ned_ecef, ecef_to_geodetic
from ..progress import progress_bar
from .align import WEIGHTS, AlignContext, align
from .cache import SolveCache, cached_acquisition_table, cached_camera_uncertainty
from .identify import CameraGeometry, identify_targets, nominal_matrix
from .pod import PodCamera, monte_carlo_pod, pod_uncertainty
from .reasons import refusal
from .result import CameraResult, SessionResult
from .uncertainty import with_monte_carlo
from .windows import camera_position, mean_attitude_rad

__all__ = ["solve_session", "solve_camera", "identification_order", "size_hint_from"]


def _geometry(session: Session, cam: CameraSpec, acq) -> CameraGeometry:
    survey = session.camera_positions[cam.id].epochs[["x_m", "y_m", "z_m"]].to_numpy().mean(axis=0)
    lat, lon, _ = ecef_to_geodetic(survey)
    M_ecef_body = (M321(*mean_attitude_rad(acq)) @ M_ned_ecef(float(lat), float(lon))).T
    cam_ecef, cam_cov = camera_position(session, cam.id, M_ecef_body)
    lat, lon, _ = ecef_to_geodetic(cam_ecef)
    return CameraGeometry(cam.id, session.intrinsics[cam.id], cam_ecef, cam_cov, float(lat), float(lon),
                          nominal_matrix(cam.nominal_ypr_deg), M_ecef_body, cam.nominal_sigma_deg)


def solve_camera(session: Session, acq, cam: CameraSpec, *, progress, weights: str = "error-model",
                 estimate_position: bool | str = False, cache: SolveCache | None = None,
                 size_hint_m: float | None = None) -> tuple:
    """(Alignment, detections) of one camera from the acquisition table (see
    :func:`~boresight.estimate.windows.acquisition_table`); ``cache``: as :func:`solve_session`'s;
    ``size_hint_m``: the target diameter measured in an earlier camera (see
    :func:`~boresight.estimate.identify.identify_targets`)."""
    geo = _geometry(session, cam, acq)
    ctx = AlignContext(session, geo, acq.set_index("id"), cam.nominal_ypr_deg, weights, cam.antenna_offset_sigma_m,
                       estimate_position)

    ident = identify_targets(session, acq, geo, progress=progress, cache=cache, size_hint_m=size_hint_m)
    if ident.points.empty:
        raise refusal("no_images", camera=cam.id)
    return align(ctx, ident.points), ident


def size_hint_from(diameter_m: float | None) -> float | None:
    """A camera's measured target diameter (m) as the size the next cameras search for, rounded to 1/8 octave
    (the search spans 0.6-1.7 x): a measurement moving a little as images arrive (``watch``) keeps its
    cached searches. None for no (or no positive finite) diameter."""
    if diameter_m is None or not np.isfinite(diameter_m) or diameter_m <= 0:
        return None
    return float(2.0 ** (round(8.0 * np.log2(diameter_m)) / 8.0))


def identification_order(session: Session, n_images: dict) -> list:
    """The cameras in the order their targets are identified: the fewest pixels to search at every size first
    (``n_images[id]`` images x width x height), ties in the session's order."""
    return sorted(session.cameras, key=lambda c: n_images[c.id] * session.intrinsics[c.id].width
                  * session.intrinsics[c.id].height)


def solve_session(session: Session | str | os.PathLike, *, threads: int | None = 1, **kw) -> SessionResult:
    """Solve every camera of a session (see :func:`_solve_session` for the keywords). ``cache``: a
    :class:`~boresight.estimate.cache.SolveCache` whose stores keep each image's candidate search, each
    window's row and each camera's analytic uncertainty between solves of the same (growing) data, as
    ``boresight watch`` does; default None: nothing kept (the result is the same either way). ``threads``: the
    BLAS/LAPACK and OpenCV threads the solve may use (default 1: its linear algebra is small and many, and a
    thread pool only spins; ``None``: the libraries' defaults)."""
    if threads is None:
        return _solve_session(session, **kw)
    before = cv2.getNumThreads()
    cv2.setNumThreads(int(threads))
    try:
        with threadpool_limits(limits=int(threads)):
            return _solve_session(session, **kw)
    finally:
        cv2.setNumThreads(before)


def _solve_session(session: Session | str | os.PathLike, *, progress: bool = False, uncertainty: bool = True,
                   mc_trials: int = 0, seed: int = 0, weights: str | None = None,
                   posterior_steps: int = 0, estimate_position: bool | str | None = None,
                   cache: SolveCache | None = None) -> SessionResult:
    """Solve every camera of a session. ``weights``: the q-method's, "equal" or "error-model" (default: the
    session's ``[solve] weights``); ``posterior_steps`` > 0 also samples each camera's posterior with emcee
    (:func:`boresight.estimate.posterior.posterior_result`); ``estimate_position`` True / False / "auto"
    estimates each camera's position with its rotation (default: the session's ``[solve] estimate_position``).
    Raises ``InputError`` on bad input and ``SolveError`` when a camera cannot be aligned trustworthily."""
    if not isinstance(session, Session):
        session = load_session(session)
    weights = weights or session.solve.weights
    if weights not in WEIGHTS:
        raise InputError(f"{quoted(weights)} is not one of {', '.join(WEIGHTS)}", field="weights")
    acq = cached_acquisition_table(session, cache)
    n_images = {c.id: int((session.acquisitions[c.id].astype(str) != "").sum()) for c in session.cameras}
    solved, refused, hint = {}, {}, None
    with progress_bar(progress, total=sum(n_images.values()), desc="targets", unit="image") as bar:
        # the target size a camera's images measure sizes the search of the next (the same target), each
        # camera's own confirmed size that of the cameras after it
        for cam in identification_order(session, n_images):
            try:
                solved[cam.id] = solve_camera(session, acq, cam, progress=bar, weights=weights,
                                              estimate_position=session.solve.estimate_position
                                              if estimate_position is None else estimate_position, cache=cache,
                                              size_hint_m=hint)
            except (InputError, SolveError) as err:
                refused[cam.id] = err
                continue
            hint = size_hint_from(solved[cam.id][1].measured_diameter_m) or hint
    if refused:     # the first refused camera in the session's order, whichever was identified first
        raise next(refused[c.id] for c in session.cameras if c.id in refused)
    aligned = {c.id: solved[c.id] for c in session.cameras}     # the session's order
    if not uncertainty:
        cameras = {cid: CameraResult(a, None, ident, ident.warnings) for cid, (a, ident) in aligned.items()}
        return SessionResult(session, acq, cameras, session.declination)
    analytic = {cid: cached_camera_uncertainty(a.observations, a.M_cam_body, cache) for cid, (a, _) in aligned.items()}
    pod_cams = [PodCamera(cid, a.observations, a.M_cam_body, analytic[cid].J_euler, analytic[cid].J_axes)
                for cid, (a, _) in aligned.items()]
    pod = pod_uncertainty(pod_cams)
    draws = {}
    if mc_trials:
        mc, mc_rel = monte_carlo_pod(pod_cams, mc_trials, seed=seed)
        draws = {cid: mc[:, k] for k, cid in enumerate(aligned)}
        pod = replace(pod, relative=tuple(
            replace(r, mc_sigma_deg=dict(zip(ANGLES, np.degrees(mc_rel[r.from_id, r.to_id].std(0, ddof=1)).tolist())))
            for r in pod.relative))
    cameras = {}
    for cid, (alignment, ident) in aligned.items():
        u = with_monte_carlo(analytic[cid], draws[cid]) if cid in draws else analytic[cid]
        post, warn = None, None
        if posterior_steps:
            from .posterior import posterior_result  # emcee: only when asked for
            with progress_bar(progress, total=posterior_steps, desc=f"posterior {cid}", unit="step") as bar:
                post, warn = posterior_result(alignment.observations, alignment.M_cam_body, n_steps=posterior_steps,
                                              seed=seed, progress=bar)
        warnings = ident.warnings + tuple(u.warnings) + ((warn,) if warn else ())
        cameras[cid] = CameraResult(alignment, u, ident, warnings, post)
    datum = None
    if session.marks:                # the body axes the reference marks define (estimate.datum)
        from .datum import solve_datum
        datum = solve_datum(session, acq, pod_cams, session.quality.outlier_sigma)
    return SessionResult(session, acq, cameras, session.declination, pod, datum)

