"""The text ``boresight plan`` prints: the pod's answer first (each camera's sigma, its points, the floor
marks), the headings, then the single-camera tables (Table 2, the recommended distance, the predicted sigma)."""

from __future__ import annotations

__all__ = ["format_plan", "format_pod", "format_recorded", "format_headings"]


def format_plan(result) -> str:
    """Human-readable tables of :func:`boresight.planning.single.plan`'s result: the pod's answer first (as
    recorded or planned, the headings), the single-camera tables after it."""
    lines, pod = [], result.get("pod")
    if pod:
        lines += [format_recorded(pod) if pod.get("as_recorded") else format_pod(pod), ""]
        if result.get("headings"):
            lines += [format_headings(result["headings"]), ""]
        lines += [f"single camera ({result['hfov_deg']:g} x {result['vfov_deg']:g} deg, IFOV "
                  f"{result['ifov_deg']:.3g} deg: the pod's widest)"]
    lines += ["distance [m]   FOV width [m]  FOV height [m]  IFOV length [m]"]
    for r in result["rows"]:
        lines.append(f"{r['distance_m']:12.3g}   {r['width_m']:13.3g}  {r['height_m']:14.3g}  {r['ifov_m']:15.2e}")
    lines.append(f"GPS rms {result['target_sigma_m'] * 1e3:.2f} mm = IFOV length at "
                 f"{result['recommended_distance_m']:.2f} m ("
                 + ("the paper's rule of thumb; the pod's distance above is chosen by its predicted sigma in the "
                    "hangar)" if pod and pod.get("distance_choice") else "recommended target distance)"))
    lines.append("")
    lines.append("distance [m]  points  sigma yaw [deg]  sigma pitch [deg]  sigma roll [deg]  dominant")
    for p in result["predicted"]:
        lines.append(f"{p['distance_m']:12.3g}  {p['points']:6d}  {p['sigma_yaw_deg']:15.3f}  "
                     f"{p['sigma_pitch_deg']:17.3f}  {p['sigma_roll_deg']:16.3f}  {p['dominant_source']}")
    if result.get("headings") and not pod:
        lines += ["", format_headings(result["headings"])]
    return "\n".join(lines)


def _sigma_lines(pod: dict) -> list[str]:
    """Each camera's and each pair's predicted 1-sigma (deg)."""
    lines = ["camera or pair        points  sigma yaw [deg]  sigma pitch [deg]  sigma roll [deg]"]
    for c in pod["cameras"]:
        s = c["sigma_deg"]
        lines.append(f"{c['id']:<20} {c['n_points']:7d}  {s['yaw']:15.4f}  {s['pitch']:17.4f}  {s['roll']:16.4f}")
    for r in pod["relative"]:
        s = r["sigma_deg"]
        lines.append(f"{r['to'] + ' from ' + r['from']:<20} {'':>7}  {s['yaw']:15.4f}  {s['pitch']:17.4f}  "
                     f"{s['roll']:16.4f}  (relative rotation)")
    return lines


def format_pod(pod: dict) -> str:
    """The pod plan as ``boresight plan`` prints it, its answer first: each camera's and pair's predicted
    1-sigma with the points it sees, then the positions to mark on the floor."""
    hangar = pod.get("hangar")
    lines = [f"pod plan: {len(pod['targets'])} target positions at {pod['distance_m']:.2f} m for "
             f"{len(pod['cameras'])} cameras (reference camera {pod['reference_camera']})"]
    if hangar:
        lines.append(_hangar_line(hangar))
    if pod.get("distance_choice"):
        c = pod["distance_choice"]
        lines.append(f"distance {c['distance_m']:.2f} m: the shortest at which every camera's worst angle is within "
                     f"{c['within']:.0%} of the best its layout in this hangar reaches up to the room")
    lines += [*_sigma_lines(pod), "",
              "target positions to mark (body frame from the projection centres: x nose, y right, z down; azimuth "
              "from the nose, positive right" + ("; height above the floor" if hangar else "") + ")",
              "point  for        distance [m]  azimuth [deg]  elevation [deg]   x [m]    y [m]    z [m]"
              + ("  height [m]" if hangar else "") + "  seen by"]
    for t in pod["targets"]:
        h = f"  {t['height_above_floor_m']:10.2f}" if hangar else ""
        lines.append(f"{t['point']:5d}  {t['designed_for']:<10} {t['distance_m']:12.3f}  {t['azimuth_deg']:+13.2f}  "
                     f"{t['elevation_deg']:+15.2f}  {t['x_m']:+7.3f}  {t['y_m']:+7.3f}  {t['z_m']:+7.3f}{h}  "
                     f"{' '.join(t['seen_by'])}")
    return "\n".join(lines)


def _hangar_line(h: dict) -> str:
    from ..planning.hangar import Hangar
    return Hangar.from_dict(h).describe(how="--floor-m, --target-height-m, --room-m")


def format_recorded(pod: dict) -> str:
    """``plan --as-recorded``: each camera's and pair's predicted 1-sigma for the session's recorded targets."""
    looks = ", ".join(f"{c['id']} from {'its ' + c['looks_from'] if c['looks_from'] != 'solve' else 'the solve'}"
                      for c in pod["cameras"])
    return "\n".join([f"as recorded: the session's own targets (where each camera looks: {looks})",
                      *_sigma_lines(pod)])


def format_headings(cameras: list[dict]) -> str:
    """One line per camera: the headings (sessions) that reach the target yaw 1-sigma."""
    lines = []
    for c in cameras:
        h = c["headings"]
        if h["headings"] is None:
            lines.append(f"{c['id']}: yaw 1-sigma {h['sigma_yaw_deg']:.4f} deg cannot reach "
                         f"{h['required_yaw_sigma_deg']:g} deg by more headings: what does not average "
                         f"({h['floor_deg']:.4f} deg) is above it")
        else:
            lines.append(f"{c['id']}: {h['headings']} session(s) on different headings reach yaw 1-sigma "
                         f"{h['required_yaw_sigma_deg']:g} deg (one: {h['sigma_yaw_deg']:.4f} deg, heading bias part "
                         f"{h['heading_part_deg']:.4f} deg averaging like 1/sqrt(k), floor {h['floor_deg']:.4f} deg)")
    return "\n".join(lines + ["(assumes the AHRS heading bias changes with the heading; a constant bias in the body "
                              "frame repeats unless the aircraft is re-levelled and re-headed)"])
