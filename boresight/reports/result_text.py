"""The per-camera table of a result.json, as text: what ``make demo`` prints after ``boresight report`` (which
solved the session once and wrote result.json), so that the demo does not solve it a second time.

    python -m boresight.reports.result_text reports/demo/result.json
"""

from __future__ import annotations

import sys

__all__ = ["result_table", "main"]

_ANGLES = ("yaw", "pitch", "roll")


def result_table(data: dict) -> str:
    """Per camera: points used, yaw/pitch/roll (deg, 3-2-1), rms (deg), the analytic 1-sigma and, when run, the
    Monte Carlo 1-sigma; then the session's verdict (result.json ``verdict``)."""
    head = f"{'camera':<10} {'n used':>6} {'yaw':>9} {'pitch':>9} {'roll':>9} {'rms':>7}   {'1-sigma y/p/r':>23}"
    mc = max((c.get("mc_trials") or 0 for c in data.get("cameras", [])), default=0)
    if mc:
        head += f"   {f'MC 1-sigma ({mc} trials)':>23}"
    lines = [f"session {data.get('session', '')}: camera rotation w.r.t. the AHRS body frame (deg, 3-2-1)", head]
    for c in data.get("cameras", []):
        line = (f"{c['id']:<10} {c['n_used']:>6} " + " ".join(f"{c[f'{a}_deg']:>9.3f}" for a in _ANGLES)
                + f" {c['rms_deg']:>7.3f}   " + " ".join(f"{c['sigma_deg'][a]:>7.3f}" for a in _ANGLES))
        if c.get("mc_sigma_deg"):
            line += "   " + " ".join(f"{c['mc_sigma_deg'][a]:>7.3f}" for a in _ANGLES)
        lines.append(line)
    verdict = data.get("verdict") or {}
    if verdict.get("pass") is None:
        lines.append("verdict: no requirement stated (session.toml [requirements] or --require-*)")
    else:
        failed = verdict.get("cameras_failed") or []
        word = "PASS" if verdict["pass"] else "FAIL"
        lines.append(f"verdict: {word}" + (f" ({', '.join(failed)})" if failed else ""))
    return "\n".join(lines)


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m boresight.reports.result_text RESULT_JSON", file=sys.stderr)
        return 2
    from ..errors import InputError
    from ..formats.result_json import read_result_json
    try:
        print(result_table(read_result_json(args[0])))
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
