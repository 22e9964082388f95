"""index.html of watch: the status for the crew, refreshing itself, readable from the file system with no
server and no network (inline SVG figures and style, no script, nothing fetched).

Per camera a view of its frame (SVG, class ``figure``): the points used (green discs), rejected (red
crosses) and suggested (blue rings numbered in the order to place them); its 1-sigma, verdict and the
next placements as floor marks. The top line says ``done`` (element ``id="done"``) or why not.
"""

from __future__ import annotations

import html

__all__ = ["REFRESH_S", "page_html"]

REFRESH_S = 5
_W = 360.0


def _esc(x) -> str:
    return html.escape(str(x), quote=True)


def _figure(cam: dict, width: int, height: int, points: list, suggested: list) -> str:
    k = _W / width
    h = height * k
    parts = [f'<svg class="figure" data-camera="{_esc(cam["id"])}" xmlns="http://www.w3.org/2000/svg" '
             f'width="{_W:.0f}" height="{h:.0f}" viewBox="0 0 {_W:.0f} {h:.0f}" role="img" '
             f'aria-label="view of camera {_esc(cam["id"])}">',
             f'<rect x="0.5" y="0.5" width="{_W - 1:.0f}" height="{h - 1:.0f}" fill="#f4f4f4" stroke="#333"/>']
    for p in points:
        if p.get("u_px") is None or p.get("v_px") is None:
            continue
        x, y = p["u_px"] * k, p["v_px"] * k
        title = f"<title>{_esc(p['acquisition'])}: {_esc(p.get('reason') or 'used')}</title>"
        if p["used"]:
            parts.append(f'<circle class="used" cx="{x:.1f}" cy="{y:.1f}" r="4" fill="#2a2">{title}</circle>')
        else:
            parts.append(f'<g class="rejected" stroke="#c22" stroke-width="2">{title}'
                         f'<line x1="{x - 4:.1f}" y1="{y - 4:.1f}" x2="{x + 4:.1f}" y2="{y + 4:.1f}"/>'
                         f'<line x1="{x - 4:.1f}" y1="{y + 4:.1f}" x2="{x + 4:.1f}" y2="{y - 4:.1f}"/></g>')
    for i, (u, v) in enumerate(suggested, 1):
        x, y = u * k, v * k
        parts.append(f'<g class="suggested"><circle cx="{x:.1f}" cy="{y:.1f}" r="7" fill="none" stroke="#22c" '
                     f'stroke-width="2"/><text x="{x + 9:.1f}" y="{y + 4:.1f}" font-size="12" fill="#22c">{i}'
                     '</text></g>')
    parts.append("</svg>")
    return "".join(parts)


def _sigma(s) -> str:
    return "not yet" if s is None else " / ".join(f"{s[a]:.3f}" for a in ("yaw", "pitch", "roll"))


def _verdict(v) -> str:
    if v is None:
        return "not solved yet"
    if v.get("pass") is None:
        return _esc(v.get("reason", "no requirement stated"))
    return "pass" if v["pass"] else "fail: " + _esc("; ".join(
        f"{c['name']} {c['value']} > {c['limit']}" if c["name"] != "n_used" else f"n_used {c['value']} < {c['limit']}"
        for c in v["checks"] if not c["pass"]))


def _next_table(items) -> str:
    if not items:
        return "<p>no suggestion</p>"
    rows = "".join(
        f"<tr><td>{i}</td><td>{n['x_m']:+.2f}</td><td>{n['y_m']:+.2f}</td><td>{n['z_m']:+.2f}</td>"
        f"<td>{n['distance_m']:.2f}</td><td>{n['azimuth_deg']:+.1f}</td><td>{n['elevation_deg']:+.1f}</td>"
        f"<td>{_esc(' '.join(n['seen_by']))}</td><td>{_sigma(n['sigma_after_deg'])}</td></tr>"
        for i, n in enumerate(items, 1))
    return ("<table><tr><th>#</th><th>ahead [m]</th><th>right [m]</th><th>down [m]</th><th>distance [m]</th>"
            "<th>azimuth [deg]</th><th>elevation [deg]</th><th>seen by</th><th>sigma after y/p/r [deg]</th></tr>"
            + rows + "</table>")


def page_html(status: dict, views: dict) -> str:
    """The page of ``status`` (status.json's dict). ``views``: {camera id: (width, height, points,
    suggested pixels)}, ``points`` the result.json points of the camera (``acquisition, used, reason, u_px,
    v_px``), ``suggested`` [(u, v)] of its ``next`` placements."""
    done = status["done"]
    top = (f'<p id="done" class="{"done" if done else "not-done"}">{"done" if done else "not done"}: '
           f'{_esc(status["why"])}</p>')
    cams = []
    for c in status["cameras"]:
        w, h, points, suggested = views.get(c["id"], (640, 480, [], []))
        cams.append(f'<section><h2>camera {_esc(c["id"])}</h2><p>points used {c["n_used"]}; 1-sigma yaw / pitch / '
                    f'roll [deg] {_sigma(c["sigma_deg"])}; verdict {_verdict(c["verdict"])}</p>'
                    + _figure(c, w, h, points, suggested) + "<h3>next placements (body axes from the pod centre)</h3>"
                    + _next_table(c["next"]) + "</section>")
    wins = "".join(f"<tr class=\"{'used' if w['used'] else 'rejected'}\"><td>{_esc(w['id'])}</td>"
                   f"<td>{'used' if w['used'] else 'rejected'}</td><td>{_esc(w['reason'] or '')}</td></tr>"
                   for w in status["windows"])
    return ("<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
            f'<meta http-equiv="refresh" content="{REFRESH_S}">'
            f"<title>boresight watch: {_esc(status['session'])}</title><style>"
            "body{font-family:sans-serif;margin:1em}#done{font-size:1.6em;font-weight:bold;padding:.3em}"
            ".done{background:#cfc}.not-done{background:#fec}table{border-collapse:collapse;margin:.5em 0}"
            "td,th{border:1px solid #999;padding:2px 6px;font-size:.9em}tr.rejected{background:#fdd}"
            "section{display:inline-block;vertical-align:top;margin:0 1em 1em 0}</style></head><body>"
            f"<h1>boresight watch: {_esc(status['session'])}</h1>{top}<p>updated {_esc(status['updated'])} "
            f"(this page reloads every {REFRESH_S} s)</p>" + "".join(cams)
            + "<h2>windows</h2><table><tr><th>id</th><th>state</th><th>reason and what to do</th></tr>"
            + wins + "</table></body></html>")
