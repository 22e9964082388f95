"""The session report's uncertainty tables: analytic vs Monte Carlo (and the notebook's emcee) 1-sigma,
the 1-sigma about each camera's axes, the chi-square, the 6-DoF position, the cameras' relative rotations
and the posterior the solve sampled. Each takes a ``SessionResult`` (or rows of one) and returns HTML with
the ids and classes :mod:`boresight.reports.session_report` documents."""

from __future__ import annotations

import numpy as np

from ..estimate.error_model import body_rotations
from ..geometry.attitude import ANGLES
from .html import escape, fmt, table

__all__ = ["DECIMALS", "COMMON_ROTATIONS", "posterior_html", "uncertainty_html", "position_html", "relative_html",
           "posterior_result_html"]

#: printed precision (decimals) of the summary's columns (``deg``, ``sigma``, ``rms``, ``nominal``), of the
#: uncertainty section's 1-sigma (``uncertainty``: the sigma, position and relative tables), the 6-DoF
#: position (``mm``) and the posterior table (``posterior``)
DECIMALS = {"deg": 3, "sigma": 3, "rms": 3, "nominal": 3, "uncertainty": 4, "mm": 1, "posterior": 3}
#: the error sources that rotate the body frame alike for every camera (the source table's ``rotates_body``):
#: they cancel in a relative rotation
COMMON_ROTATIONS = {s.name: s.label for s in body_rotations()}


def posterior_html(rows: list[tuple[str, dict, dict]]) -> str:
    """Analytic vs emcee posterior 1-sigma per camera: rows of (camera id, analytic sigma_deg, summary)."""
    header = ["camera"] + [f"{k} 1-sigma {a}" for a in ANGLES for k in ("analytic", "posterior")] + [
        "acceptance", "effective samples (min)"]
    body = []
    for cam_id, analytic, summ in rows:
        row = [("camera", cam_id)]
        for a in ANGLES:
            row += [(f"analytic_{a}", fmt(analytic[a], 3)), (f"posterior_{a}", fmt(summ["sigma_deg"][a], 3))]
        row.append(("acceptance", fmt(summ["acceptance_fraction"], 2)))
        row.append(("ess", "-" if not summ["ess"] else f"{min(summ['ess'].values()):.0f}"))
        body.append(row)
    return table("posterior", header, body, "1-sigma (deg): first-order propagation vs emcee posterior")


def _gimbal(c) -> bool:
    from ..estimate.uncertainty import GIMBAL_WARNING_DEG
    return abs(float(c.ypr_deg[1])) > GIMBAL_WARNING_DEG


def uncertainty_html(sol) -> str:
    """Analytic vs Monte Carlo 1-sigma of the 3-2-1 angles and the 1-sigma of small rotations about each
    camera's own axes (``sigma_axes_deg``, x the optical axis: defined at any mounting), with a warning
    under the table for a camera near nadir (|pitch| beyond ``GIMBAL_WARNING_DEG``, where yaw and roll
    trade off); the chi-square test and the observability, per camera."""
    from ..estimate.uncertainty import GIMBAL_WARNING_DEG

    d = DECIMALS["uncertainty"]
    sig_rows, sig_attrs, chi_rows, gimbal = [], [], [], []
    for c in sol.cameras.values():
        u = c.uncertainty
        if u is None:
            continue
        a, mc, ax = u.sigma_deg, u.mc_sigma_deg or {}, u.sigma_axes_deg or {}
        row = [("camera", escape(c.id))]
        for ang in ANGLES:
            row += [(f"sigma_{ang}_deg", fmt(a.get(ang), d)), (f"mc_sigma_{ang}_deg", fmt(mc.get(ang), d))]
        row.append(("mc_trials", str(u.mc_trials or "-")))
        row += [(f"sigma_{k}_deg", fmt(ax.get(k), d)) for k in "xyz"]
        sig_rows.append(row)
        near = _gimbal(c)
        sig_attrs.append(f'data-camera="{escape(c.id)}"' + (' class="gimbal"' if near else ""))
        if near:
            gimbal.append(f"<li><b>{escape(c.id)}</b> is near nadir (pitch {c.ypr_deg[1]:.1f} deg): its 3-2-1 yaw "
                          f"and roll trade off and their 1-sigma ({fmt(a.get('yaw'), 3)} and {fmt(a.get('roll'), 3)} "
                          f"deg) say little; judge the mounting by the 1-sigma about its own axes: x (optical "
                          f"axis) {fmt(ax.get('x'), 3)}, y {fmt(ax.get('y'), 3)}, z {fmt(ax.get('z'), 3)} deg</li>")
        chi, obs = u.chi_square, u.observability
        chi_rows.append([("camera", escape(c.id)), ("chi2", fmt(chi.get("chi2"), 2)), ("dof", escape(chi.get("dof"))),
                         ("variance_factor", fmt(chi.get("variance_factor"), 3)),
                         ("p_value", fmt(chi.get("p_value"), 3)),
                         ("weakest_axis", fmt(obs.get("weakest_axis_to_optical_axis_deg"), 1)),
                         ("warnings text", "<br>".join(escape(w) for w in c.warnings) or "none")])
    header = (["camera"] + [f"{k} {ang}" for ang in ANGLES for k in ("analytic", "Monte Carlo")] + ["MC trials"]
              + ["about x (optical axis)", "about y", "about z"])
    chi_header = ["camera", "chi-square", "dof", "variance factor", "p-value",
                  "weakest axis to optical axis (deg)", "warnings"]
    warn = ""
    if gimbal:
        warn = (f'<div class="warning" id="gimbal-warning"><b>Warning: 3-2-1 angles ill-conditioned</b> (|pitch| '
                f'> {GIMBAL_WARNING_DEG:g} deg)<ul>{"".join(gimbal)}</ul></div>')
    return (table("sigma", header, sig_rows, "1-sigma (deg): yaw, pitch, roll analytic (first order, whole chain) "
                  "vs Monte Carlo; and the analytic 1-sigma of small rotations about the camera's own axes "
                  "(x optical, y right, z down in the image), defined at any mounting", sig_attrs)
            + warn
            + table("chi-square", chi_header, chi_rows,
                     "Residuals against the error model (chi-square, 2N - 3 degrees of freedom)"))


def position_html(sol) -> str:
    """The 6-DoF block (``CameraUncertainty.position``, the camera's position estimated with its rotation):
    per camera the offset of the projection centre from the survey and its 1-sigma in the body frame (mm),
    and each angle's 1-sigma with the position estimated and with the surveyed position (the same points).
    A note when no camera's position was estimated."""
    rows, attrs = [], []
    d, mm = DECIMALS["uncertainty"], DECIMALS["mm"]
    for c in sol.cameras.values():
        pos = c.uncertainty.position if c.uncertainty is not None else None
        if not pos:
            continue
        row = [("camera", escape(c.id))]
        row += [(f"offset_{k}_mm", fmt(1000 * v, mm)) for k, v in zip("xyz", pos["offset_body_m"])]
        row += [(f"sigma_{k}_mm", fmt(1000 * v, mm)) for k, v in zip("xyz", pos["sigma_body_m"])]
        for a in ANGLES:
            row += [(f"sigma_{a}_deg", fmt(c.uncertainty.sigma_deg.get(a), d)),
                    (f"sigma_{a}_without_deg", fmt(pos["sigma_deg_without_position"].get(a), d))]
        rows.append(row)
        attrs.append(f'data-camera="{escape(c.id)}"')
    if not rows:
        return ('<p class="note" id="position-note">Camera positions surveyed, not estimated (session.toml '
                '<code>[solve] estimate_position</code>; "auto" estimates them when the targets span two distances: '
                "at one distance a shift of the projection centre looks like a rotation).</p>")
    header = (["camera"] + [f"offset {k} (mm)" for k in "xyz"] + [f"1-sigma {k} (mm)" for k in "xyz"]
              + [f"1-sigma {a} {w}" for a in ANGLES for w in ("estimated", "surveyed")])
    return table("position", header, rows,
                 "Camera position estimated with the rotation (6-DoF): the projection centre minus the survey in "
                 "the body frame (x nose, y right, z down) and its 1-sigma, mm; each angle's 1-sigma (deg) with "
                 "the position estimated and with the surveyed position (the same points)", attrs)


def _common_yaw(c) -> float | None:
    """The part (deg, root sum of squares) of a camera's yaw 1-sigma from :data:`COMMON_ROTATIONS`."""
    budget = c.uncertainty.error_budget_deg if c.uncertainty is not None else {}
    parts = [budget[k]["yaw"] for k in COMMON_ROTATIONS if k in budget]
    return float(np.sqrt(np.sum(np.square(parts)))) if parts else None


def relative_html(sol) -> str:
    """The camera-to-camera rotations (``SessionResult.pod.relative``: ``M_to_from = M_to_body @
    M_from_body.T`` = M321(yaw, pitch, roll)) with their analytic 1-sigma, the Monte Carlo 1-sigma when it
    was run, the 1-sigma of small rotations about the ``to`` camera's axes, and each camera's own yaw 1-sigma
    beside the relative one; then a sentence with the numbers: how much of each camera's yaw 1-sigma the
    common rotations (AHRS bias, declination) make, which cancel in a relative rotation, and whether the
    relative yaw 1-sigma is below either camera's. A pair whose 3-2-1 angles are ill-conditioned (the
    relative rotation or a camera near pitch +-90 deg) is compared in small rotations about the ``to``
    camera's axes instead."""
    from ..estimate.uncertainty import GIMBAL_WARNING_DEG

    pod = getattr(sol, "pod", None)
    if pod is None or not pod.relative:
        return ('<p class="note" id="relative-note">No relative rotation: '
                + ("one camera only." if len(sol.cameras) < 2 else "no uncertainty computed.") + "</p>")
    d, dd = DECIMALS["deg"], DECIMALS["uncertainty"]
    mc = any(r.mc_sigma_deg for r in pod.relative)
    header = (["from", "to", "yaw (deg)", "pitch (deg)", "roll (deg)", "1-sigma yaw", "1-sigma pitch", "1-sigma roll"]
              + ([f"Monte Carlo {a}" for a in ANGLES] if mc else [])
              + ["about x of to", "about y", "about z", "yaw 1-sigma, from alone", "yaw 1-sigma, to alone"])
    rows, attrs, pairs, gimbal = [], [], [], []
    for r in pod.relative:
        sd = np.sqrt(np.diag(np.asarray(r.covariance_deg2, float)))
        sd_axes = np.sqrt(np.diag(np.asarray(r.covariance_axes_deg2, float)))
        a, b = sol.cameras[r.from_id], sol.cameras[r.to_id]
        sa, sb = (c.uncertainty.sigma_deg["yaw"] if c.uncertainty else None for c in (a, b))
        row = [("camera from", escape(r.from_id)), ("camera to", escape(r.to_id))]
        row += [(f"{ang}_deg", fmt(v, d)) for ang, v in zip(ANGLES, r.ypr_deg)]
        row += [(f"sigma_{ang}_deg", fmt(v, dd)) for ang, v in zip(ANGLES, sd)]
        if mc:
            row += [(f"mc_sigma_{ang}_deg", fmt((r.mc_sigma_deg or {}).get(ang), dd)) for ang in ANGLES]
        row += [(f"sigma_{k}_deg", fmt(v, dd)) for k, v in zip("xyz", sd_axes)]
        row += [("sigma_yaw_from_deg", fmt(sa, dd)), ("sigma_yaw_to_deg", fmt(sb, dd))]
        rows.append(row)
        attrs.append(f'data-pair="{escape(r.from_id)}/{escape(r.to_id)}"')
        if abs(r.ypr_deg[1]) > GIMBAL_WARNING_DEG or _gimbal(a) or _gimbal(b):
            gimbal.append((r, sd_axes, b))
        elif sa is not None and sb is not None:
            pairs.append((r, float(sd[0]), sa, sb))
    common = ", ".join(f"{fmt(_common_yaw(c), 3)} of {escape(c.id)}'s {fmt(c.uncertainty.sigma_deg['yaw'], 3)}"
                       for c in sol.cameras.values() if c.uncertainty is not None and _common_yaw(c) is not None)
    name = lambda r: f"{escape(r.from_id)}→{escape(r.to_id)}"  # noqa: E731
    smaller = [p for p in pairs if p[1] < min(p[2], p[3])]
    larger = [p for p in pairs if p not in smaller]
    text = ("In a relative rotation the errors common to the cameras cancel: the "
            + " and the ".join(COMMON_ROTATIONS.values()) + " rotate the body frame alike for every camera, and "
            "M_to_from = M_to_body M_from_body<sup>T</sup> does not see that rotation.")
    if common:
        text += f" Here they make {common} deg of yaw 1-sigma."
    if smaller:
        text += (" The relative yaw 1-sigma is " + ", ".join(f"{fmt(s, 3)} deg for {name(r)}" for r, s, _, _ in smaller)
                 + ": smaller than either camera's own yaw 1-sigma.")
    for r, s, sa, sb in larger:
        text += (f" For {name(r)} the relative yaw 1-sigma, {fmt(s, 3)} deg, is not below both cameras' own "
                 f"({fmt(sa, 3)} and {fmt(sb, 3)} deg): there the per-camera terms (target GPS, pixels, camera "
                 "survey) dominate.")
    for r, sd_axes, b in gimbal:
        own = b.uncertainty.sigma_axes_deg if b.uncertainty is not None else {}
        text += (f" For {name(r)} the 3-2-1 angles are ill-conditioned (relative pitch {r.ypr_deg[1]:.1f} deg"
                 + "".join(f"; {escape(c.id)} near nadir" for c in (sol.cameras[r.from_id], b) if _gimbal(c))
                 + f"): about {escape(b.id)}'s axes the relative 1-sigma is "
                 + ", ".join(f"{k} {fmt(v, 3)}" for k, v in zip("xyz", sd_axes))
                 + f" deg, {escape(b.id)}'s own " + ", ".join(f"{k} {fmt(own.get(k), 3)}" for k in "xyz") + " deg.")
    caption = ("Relative rotations M_to_from = M_to_body M_from_body^T = M321(yaw, pitch, roll) (deg) with their "
               "analytic 1-sigma" + (" and the Monte Carlo 1-sigma (common terms drawn once per trial for every "
                                     "camera)" if mc else "")
               + "; the 1-sigma of small rotations about the to camera's axes (x optical); each camera's own yaw "
               "1-sigma")
    return table("relative", header, rows, caption, attrs) + f'<p class="note" id="relative-note">{text}</p>'


def posterior_result_html(sol) -> str:
    """The posterior the solve sampled (``CameraResult.posterior``, result.json ``cameras[].posterior``): per
    camera and angle the estimate, the analytic 1-sigma, the posterior mean, the central 68 % and 95 %
    intervals and the 68 % half-width, the autocorrelation time, the acceptance and the chain's size."""
    d = DECIMALS["posterior"]
    rows, attrs = [], []
    for c in sol.cameras.values():
        post = c.posterior
        if post is None:
            continue
        sigma = c.uncertainty.sigma_deg if c.uncertainty is not None else {}
        tau = post.get("autocorr_time") or {}
        for a, est in zip(ANGLES, c.ypr_deg):
            p = post[a]
            rows.append([("camera", escape(c.id)), ("text angle", a), ("estimate_deg", fmt(est, d)),
                         ("sigma_deg", fmt(sigma.get(a), d)), ("mean_deg", fmt(p["mean"], d)),
                         ("ci68_lo_deg", fmt(p["ci68"][0], d)), ("ci68_hi_deg", fmt(p["ci68"][1], d)),
                         ("ci68_half_deg", fmt((p["ci68"][1] - p["ci68"][0]) / 2, d)),
                         ("ci95_lo_deg", fmt(p["ci95"][0], d)), ("ci95_hi_deg", fmt(p["ci95"][1], d)),
                         ("autocorr_steps", fmt(tau.get(a), 0) or "-"),
                         ("acceptance", fmt(post.get("acceptance_fraction"), 2) or "-"),
                         ("steps", f"{post.get('n_steps', '-')} x {post.get('n_walkers', '-')}")])
            attrs.append(f'data-camera="{escape(c.id)}" data-angle="{a}"')
    if not rows:
        return '<p class="note" id="posterior-solve-note">The solve sampled no posterior.</p>'
    header = ["camera", "angle", "estimate", "analytic 1-sigma", "posterior mean", "68 % from", "68 % to",
              "68 % half-width", "95 % from", "95 % to", "autocorrelation (steps)", "acceptance",
              "steps x walkers"]
    return table("posterior-solve", header, rows, "Posterior sampled by the solve (result.json cameras[].posterior), "
                 "deg: mean and central 68 % / 95 % intervals of each angle; the 68 % half-width compares with "
                 "the analytic 1-sigma", attrs)
