"""The README's numbers are the demo's (issue 22): the demo session (paper preset, seed 16, as `make demo`
simulates it) solved with both estimators, each figure the README quotes compared at the precision it is
printed with, and the seed's "typical draw" claim checked against truth.json. Slow-ish: two solves of the
demo (three cameras, 38 acquisitions)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _readme() -> str:
    return " ".join(README.read_text(encoding="utf-8").split())


def _quoted(pattern: str) -> tuple[str, ...]:
    m = re.search(pattern, _readme())
    assert m, f"the README no longer says: {pattern}"
    return m.groups()


@pytest.fixture(scope="module")
def demo(simulated):
    from boresight.estimate.pipeline import solve_session
    from boresight.estimate.serialise import result_dict
    path, _ = simulated(preset="paper", seed=16)     # shared with test_print: only read
    results = {w: result_dict(solve_session(path, weights=w)) for w in ("error-model", "equal")}
    return path, results


def _sigma(data: dict, cam: str, angle: str) -> float:
    return next(c for c in data["cameras"] if c["id"] == cam)["sigma_deg"][angle]


@pytest.mark.slow
def test_estimator_roll_sigmas(demo):
    _, res = demo
    q = _quoted(r"roll 1-sigma is ([\d.]+) and ([\d.]+) deg for the visible cameras \(pan, colour\) and ([\d.]+) "
                r"deg for the IR one, against ([\d.]+), ([\d.]+) and ([\d.]+) deg with equal weights")
    got = [_sigma(res[w], cam, "roll") for w in ("error-model", "equal") for cam in ("pan", "colour", "ir")]
    assert [f"{g:.{len(s.split('.')[1])}f}" for g, s in zip(got, q)] == list(q)


@pytest.mark.slow
def test_relative_yaw_sigma(demo):
    _, res = demo
    rel, each = _quoted(r"the pan-colour yaw 1-sigma is ([\d.]+) deg against ([\d.]+) deg for each camera")
    data = res["error-model"]
    r = next(r for r in data["relative"] if {r["from"], r["to"]} == {"pan", "colour"})
    assert f"{r['sigma_deg']['yaw']:.3f}" == rel
    assert {f"{_sigma(data, c, 'yaw'):.3f}" for c in ("pan", "colour")} == {each}


@pytest.mark.slow
def test_the_demo_seed_is_a_typical_draw(demo):
    from boresight.reports.truth import error_draws, truth_errors
    path, res = demo
    within, zmax, what, draw_z = _quoted(r"every camera's error is within ([\d.]+) sigma of the truth \(\|z\| <= "
                                         r"([\d.]+) over the nine angles\) and the largest drawn common-mode error is "
                                         r"the (.+?) at ([-+\d.]+) sigma")
    truth = json.loads((path / "truth.json").read_text())
    zs = [abs(z) for r in truth_errors(res["error-model"], truth) for z in r["z"].values()]
    assert len(zs) == 9 and f"{max(zs):.2f}" == zmax and max(zs) <= float(within)
    big = max(error_draws(truth), key=lambda d: abs(d["z"]))
    assert big["what"] == what and f"{big['z']:+.2f}".replace("+", "") == draw_z.lstrip("+")
