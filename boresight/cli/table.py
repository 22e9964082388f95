"""The per-camera table printed by ``boresight solve``."""

from __future__ import annotations

__all__ = ["format_table", "posterior_lines", "verdict_lines"]


def format_table(sol) -> str:
    """The per-camera table printed by ``boresight solve``: angles, rms, 1-sigma (analytic, and Monte Carlo
    beside it when run), warnings, rejections, and the verdict against the requirements."""
    import numpy as np

    from ..estimate.verdict import session_result_verdict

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
        lines += posterior_lines(c.posterior)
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
    lines += datum_lines(getattr(sol, "datum", None))
    return "\n".join(lines + verdict_lines(session_result_verdict(sol)))


def datum_lines(datum) -> list[str]:
    """The aircraft's axes ([[marks]]): the marks and their residuals, the AHRS and each camera in the body axes
    the marks define (``estimate.datum``); none without marks."""
    if datum is None:
        return []
    lines = ["aircraft axes from the reference marks (deg, 3-2-1; M = M321 maps body-axes vectors into the frame):"]
    for m in datum.marks:
        res = "no survey fix" if m.residual_mm is None else f"residual {m.residual_mm:.1f} mm"
        lines.append(f"  mark {m.id:<12} {'used' if m.used else 'NOT USED':<8} {res}"
                     + (f": {m.reason}" if m.reason is not None else ""))
    rows = ([("AHRS (as read)", datum.ahrs)] if datum.ahrs is not None else []) + list(datum.cameras.items())
    for name, a in rows:
        s = a.sigma_deg
        lines.append(f"  {name:<20} {a.ypr_deg[0]:>9.3f} {a.ypr_deg[1]:>9.3f} {a.ypr_deg[2]:>9.3f}"
                     f"   {s[0]:>7.3f} {s[1]:>7.3f} {s[2]:>7.3f}")
    if datum.roll_from is not None:
        lines.append(f"  roll from the {datum.roll_from}")
    lines += [f"  warning: {w}" for w in datum.warnings]
    return lines


def posterior_lines(post: dict | None) -> list[str]:
    """The posterior's central 68 % and 95 % intervals per angle (deg), as ``solve --posterior`` prints them."""
    if not post:
        return []
    out = []
    for level, key in (("68 %", "ci68"), ("95 %", "ci95")):
        out.append(f"  posterior {level}: " + "   ".join(
            f"{a} [{post[a][key][0]:.3f}, {post[a][key][1]:.3f}]" for a in ("yaw", "pitch", "roll")))
    tau = post.get("autocorr_time")
    if tau:
        out.append(f"  posterior chain: {post['n_steps']} steps x {post['n_walkers']} walkers, autocorrelation time "
                   f"{max(tau.values()):.0f} steps")
    return out


def verdict_lines(verdict: dict) -> list[str]:
    """The verdict as ``solve`` prints it: PASS/FAIL per camera, each failed check with its advice (the action
    and its predicted value)."""
    from ..estimate.verdict import check_text

    if verdict["pass"] is None:
        return ["verdict: no requirement stated (session.toml [requirements] or --require-*)"]
    lines = [f"verdict: {'PASS' if verdict['pass'] else 'FAIL'}"]
    for cid, v in verdict["cameras"].items():
        if v["pass"]:
            lines.append(f"  {cid:<10} PASS")
            continue
        lines.append(f"  {cid:<10} FAIL")
        for c in v["checks"]:
            if c["pass"]:
                continue
            lines.append(f"    {check_text(c)}")
            for a in c.get("advice", []):
                pred = "" if a["predicted_deg"] is None else f": {a['predicted_deg']:.3f} deg"
                lines.append(f"      - {a['action']}{pred}")
    return lines
