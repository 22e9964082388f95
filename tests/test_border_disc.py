"""A target disc cut by the image border (issue 22): the same simulated session with its IR images cropped on
the left (and cx moved with them, so the geometry is unchanged) puts the left column's discs across the frame's
edge. The frame-clipped fit (only the pixels inside the frame) measures a disc cut by two thirds of its radius
within a small fraction of a pixel of the simulator's truth; one whose centre is at the edge is not found, and
is rejected with its own reason, not as "no candidate within ... deg"."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from PIL import Image

from boresight.estimate.identify import outside_frame_px


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    from boresight.simulate import simulate_session
    path = tmp_path_factory.mktemp("border") / "s"
    simulate_session(path, preset="paper", seed=3, camera_ids=("ir",), grid=(4, 3), grid_fill=1.0)
    return path


def _cropped(session, tmp_path, k: int):
    """The session with ``k`` columns cut off the left of every IR image, cx and the width moved with them."""
    import yaml
    out = tmp_path / f"crop{k}"
    shutil.copytree(session, out)
    for p in (out / "images" / "ir").glob("*.png"):
        Image.fromarray(np.asarray(Image.open(p))[:, k:]).save(p)
    y = out / "intrinsics" / "ir.yaml"
    text = y.read_text()
    data = yaml.safe_load(text.replace("!!opencv-matrix", ""))
    width, cx = data["image_width"], data["camera_matrix"]["data"][2]
    text = text.replace(f"image_width: {width}", f"image_width: {width - k}").replace(repr(cx), repr(cx - k))
    y.write_text(text)
    return out


def _points(path, k):
    from boresight.estimate.pipeline import solve_session
    truth = json.loads((path / "truth.json").read_text())
    c = solve_session(path).cameras["ir"]
    width = c.observations.intrinsics.width
    rows = []
    for p in c.points.itertuples():
        t = next(a for a in truth["acquisitions"] if a["id"] == p.acquisition)["images"]["ir"]
        u, v, r = t["u_px"] - k, t["v_px"], t["radius_px"]
        assert width == 320 - k
        rows.append((p, r, max(0.0, r - 0.5 - u), np.hypot(p.u_px - u, p.v_px - v)))
    return rows


def test_outside_frame_px():
    intr = type("I", (), {"width": 100, "height": 80})()
    assert outside_frame_px((50, 40), 10, intr) == 0.0
    assert outside_frame_px((5.5, 40), 10, intr) == pytest.approx(4.0)       # left edge at -4.5: 4 px beyond -0.5
    assert outside_frame_px((50, 75.5), 10, intr) == pytest.approx(6.0)      # bottom edge at 85.5 vs 79.5
    assert outside_frame_px((-30, 40), 10, intr) >= 20.0                     # wholly outside


def test_disc_cut_by_two_thirds_is_measured_by_the_clipped_fit(session, tmp_path):
    rows = _points(_cropped(session, tmp_path, 18), 18)
    cut = [(p, r, out, err) for p, r, out, err in rows if out > 0]
    assert len(cut) == 3 and all(out / r > 0.6 for _, r, out, _ in cut)
    for p, _, _, err in cut:
        assert p.used and err < 0.1, (p.acquisition, err, p.reason)        # pixel sigma of the session: 0.5 px


def test_disc_cut_at_its_centre_gets_its_own_reason(session, tmp_path):
    rows = _points(_cropped(session, tmp_path, 22), 22)
    cut = [p for p, r, out, _ in rows if out > 0.9 * r]
    assert len(cut) == 3
    for p in cut:
        assert not p.used and p.reason.startswith("target disc cut by the image border: the session's rotation "
                                                  "puts it at ("), p.reason
        assert "no candidate within" not in p.reason
    assert all(p.used for p, r, out, _ in rows if out == 0)
