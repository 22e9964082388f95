"""The hangar (planning.hangar): heights above the floor and distances ahead against closed forms (a pitched
aircraft), the options winning over session.toml, every planned position inside the band and the room, the
grid over the whole view when it fits (the free-space grid, position for position), and the chosen distance
against the closed-form minimum of a known sigma curve."""

from __future__ import annotations

import numpy as np
import pytest

from boresight.errors import InputError
from boresight.geometry.attitude import M321
from boresight.planning.cameras import camera_from_fov
from boresight.planning.hangar import (
    DEFAULTS,
    WITHIN,
    Hangar,
    ahead_m,
    band_grid,
    choose_distance,
    fits,
    hangar_from,
    heights_above_floor_m,
)
from boresight.planning.pod import _grid, pod_layout


def test_heights_and_distance_ahead_of_a_pitched_aircraft():
    pitch = np.radians(10.0)
    M_ned_body = M321(0.3, pitch, 0.0).T                 # heading does not matter, the nose 10 deg up
    h = Hangar(floor_m=1.5)
    p = np.array([[10.0, 0.0, 0.0], [0.0, 0.0, 1.0]])      # 10 m along the nose; 1 m below along body z
    np.testing.assert_allclose(heights_above_floor_m(p, h, M_ned_body),
                               [1.5 + 10 * np.sin(pitch), 1.5 - np.cos(pitch)], atol=1e-12)
    np.testing.assert_allclose(ahead_m(p, M_ned_body), [10 * np.cos(pitch), np.sin(pitch)], atol=1e-12)
    np.testing.assert_allclose(heights_above_floor_m(p, h), [1.5, 0.5])      # level


def test_options_win_over_the_file_and_what_is_assumed_is_said():
    h = hangar_from({"floor_m": 1.2, "room_m": 12.0}, floor_m=1.6, target_height_m=None)
    assert (h.floor_m, h.room_m, h.target_height_m) == (1.6, 12.0, DEFAULTS["target_height_m"])
    assert h.to_dict()["stated"] == ["floor_m", "room_m"]
    assert "assumed: target_height_m" in h.describe()
    assert hangar_from().to_dict()["stated"] == []
    with pytest.raises(InputError, match="target_height_m"):
        hangar_from(target_height_m=(3.0, 0.4))
    with pytest.raises(InputError, match="room_m"):
        Hangar(room_m=float("nan"))


def _camera(h=48.6, v=37.6, ypr=(0.0, 0.0, 0.0), cid="pan"):
    return camera_from_fov(cid, h, v, 0.04, ypr)


@pytest.mark.parametrize("distance_m", [4.0, 8.0, 15.0])
def test_every_planned_position_is_inside_the_band_and_spans_it(distance_m):
    h = Hangar(floor_m=1.6, target_height_m=(0.4, 3.2), room_m=15.0)
    cam = _camera()
    body, tan, steps = band_grid(cam, 15, distance_m, 0.8, h)
    assert len(body) == 15 and fits(body, h).all()
    heights = heights_above_floor_m(body, h)
    # at 15 m the view (+-5.4 m at 80 %) is far taller than the band: the grid's rows reach its edges
    half = 0.8 * np.tan(np.radians(37.6) / 2) * distance_m
    top, bottom = min(1.6 + half, 3.2), max(1.6 - half, 0.4)
    row = 2 * half / 200                                         # the sampled rows' spacing
    assert heights.max() == pytest.approx(top, abs=row + 1e-9)
    assert heights.min() == pytest.approx(bottom, abs=row + 1e-9)


def test_the_grid_is_the_free_space_grid_where_the_view_fits():
    h = Hangar(floor_m=10.0, target_height_m=(0.0, 20.0), room_m=100.0)
    cam = _camera()
    a, ta, sa = band_grid(cam, 15, 4.0, 0.8, h)
    b, tb, sb = _grid(cam, 15, 4.0, 0.8)
    np.testing.assert_allclose(a, b, atol=1e-12)
    np.testing.assert_allclose(sa, sb)


def test_a_view_that_misses_the_band_is_refused_with_the_camera_named():
    h = Hangar(floor_m=1.5, target_height_m=(0.3, 3.0))
    with pytest.raises(InputError, match="camera up: no row of its view"):
        band_grid(_camera(ypr=(0.0, 60.0, 0.0), cid="up"), 9, 10.0, 0.8, h)


def test_the_pod_layout_in_the_hangar_keeps_every_target_inside():
    h = Hangar(floor_m=1.6, target_height_m=(0.4, 3.2), room_m=15.0)
    cams = [_camera(), _camera(24.0, 18.0, (1.0, 0.0, -1.0), "ir")]
    grid = lambda cam, n, d, spread: band_grid(cam, n, d, spread, h)          # noqa: E731
    lay = pod_layout(cams, distance_m=12.0, points=15, grid=grid)
    body = np.array([[t["x_m"], t["y_m"], t["z_m"]] for t in lay["targets"]])
    assert fits(body, h).all()
    assert {c["id"]: len(c["points"]) >= 3 for c in lay["cameras"]} == {"pan": True, "ir": True}


def test_the_chosen_distance_is_the_shortest_within_5_percent_of_the_best():
    # sigma(d) = a / d + b d: its minimum sqrt(4ab) at sqrt(a / b); the chosen distance is the smallest grid
    # distance with sigma <= 1.05 x the grid's minimum
    a, b = 4.0, 0.04
    h = Hangar(room_m=15.0)

    def sigma(d):
        return a / d + b * d

    got = choose_distance(lambda d: {"c": np.full(3, sigma(d))}, h, step_m=0.5)
    grid = np.arange(2.0, 15.0 + 1e-9, 0.5)
    best = sigma(grid).min()
    want = grid[np.flatnonzero(sigma(grid) <= (1 + WITHIN) * best)[0]]
    assert got["distance_m"] == pytest.approx(want) and want < np.sqrt(a / b)
    assert len(got["sweep"]) == len(grid)


@pytest.mark.slow  # plan --session of a recorded session, twice (its solve for the recorded layout)
def test_plan_of_a_recorded_session_in_a_hangar(paper_session, tmp_path):
    """The issue's hangar: every target inside it with its height, the distance at most the room, and each
    camera's predicted sigma per angle at most 1.15 x what the session's own recorded targets give."""
    import json

    from boresight.cli import main
    folder = paper_session[0]
    plan_json, rec_json = tmp_path / "plan.json", tmp_path / "recorded.json"
    assert main(["plan", "--session", str(folder), "--floor-m", "1.6", "--target-height-m", "0.4", "3.2",
                 "--room-m", "15", "--json", str(plan_json)]) == 0
    assert main(["plan", "--session", str(folder), "--as-recorded", "--json", str(rec_json)]) == 0
    plan, rec = json.loads(plan_json.read_text()), json.loads(rec_json.read_text())
    assert plan["hangar"] == {"floor_m": 1.6, "target_height_m": [0.4, 3.2], "room_m": 15.0,
                              "stated": ["floor_m", "target_height_m", "room_m"]}
    pod = plan["pod"]
    assert 2.0 <= pod["distance_m"] <= 15.0
    # the local level frame of the recorded session: its windows' mean attitude (independently, from the AHRS log)
    import pandas as pd
    ahrs = pd.read_csv(folder / "ahrs.csv")
    M = M321(0.0, np.radians(ahrs["pitch_deg"].mean()), np.radians(ahrs["roll_deg"].mean())).T
    body = np.array([[t["x_m"], t["y_m"], t["z_m"]] for t in pod["targets"]])
    heights = np.array([t["height_above_floor_m"] for t in pod["targets"]])
    np.testing.assert_allclose(heights, 1.6 - (body @ M.T)[:, 2], atol=2e-3)       # mean of windows vs of the log
    assert (heights >= 0.4 - 2e-3).all() and (heights <= 3.2 + 2e-3).all()
    assert ((body @ M.T)[:, 0] <= 15.0).all()
    recorded = {c["id"]: c["sigma_deg"] for c in rec["pod"]["cameras"]}
    for c in pod["cameras"]:
        for a in ("yaw", "pitch", "roll"):
            assert c["sigma_deg"][a] <= 1.15 * recorded[c["id"]][a], (c["id"], a)
