"""One vocabulary of error sources (issue 23): the source table says which sources rotate the body frame
(checked against the geometry: a body rotation dR moves every camera's estimate to M dR, so M^T dphi is the
same for every mounting), gives each of the 9 sources its own colour, and the planning figures, the
session report's common-rotation note and the planner's defaults take theirs from the one table."""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.colors import to_rgba  # noqa: E402

from boresight.estimate import error_model  # noqa: E402
from boresight.formats.session_spec import ErrorSpec  # noqa: E402
from boresight.planning.cameras import camera_from_fov  # noqa: E402
from boresight.planning.pod import pod_cameras, pod_layout  # noqa: E402
from boresight.planning.single import LIMITS, planning_inputs  # noqa: E402
from boresight.reports import planning_report as R  # noqa: E402
from boresight.reports.uncertainty_tables import COMMON_ROTATIONS  # noqa: E402

POD = (camera_from_fov("wide", 48.6, 37.6, 0.041, (-4.0, 0.0, -1.0)),
       camera_from_fov("side", 30.0, 22.0, 0.05, (35.0, -20.0, 10.0)))


def _model(**kw):
    return planning_inputs(hfov_deg=48.6, vfov_deg=37.6, ifov_deg=0.041, gps_sigma_mm=3, gps_ppm=0, **kw)["model"]


@pytest.fixture(scope="module")
def pods():
    layout = pod_layout(POD, distance_m=4.0, points=15, spread=0.8)
    return pod_cameras(POD, layout, _model(declination_sigma_deg=0.05))


def test_the_sources_that_rotate_the_body_are_those_whose_effect_is_a_body_rotation(pods):
    def body(p, name):                           # d(body-frame rotation)/d(parameters), 3 x P
        return p.M_cam_body.T @ p.J_axes[name]

    a, b = pods
    for s in error_model.common_sources():
        if s.scope != "session":
            continue                             # a camera's own source has parameters of its own
        same = np.allclose(body(a, s.name), body(b, s.name), rtol=1e-4, atol=1e-6 * np.abs(body(a, s.name)).max())
        assert same == s.rotates_body, s.name
    assert {s.name for s in error_model.body_rotations()} == {"ahrs_bias", "declination"}
    assert COMMON_ROTATIONS == {s.name: s.label for s in error_model.body_rotations()}


def test_every_source_has_its_own_colour_and_the_figures_use_it():
    colours = [s.colour for s in error_model.SOURCES]
    assert len(error_model.SOURCES) == 9 and len(set(colours)) == 9 and "tab:olive" not in colours
    m = _model(declination_sigma_deg=0.05, camera_sigma_mm=2.0, ahrs_noise_sigma_deg=0.01)
    from boresight.planning.single import sweep

    sw = sweep(m, "distance_m", [2.0, 4.0, 8.0], distance_m=4.0, points=15)
    fig = R.plot_sweep(sw, xlabel="d")
    drawn = {line.get_label(): line.get_color() for line in fig.axes[0].get_lines()}
    for s in error_model.SOURCES:
        if s.label in drawn:
            assert to_rgba(drawn[s.label]) == to_rgba(s.colour), s.name
    assert sum(s.label in drawn for s in error_model.SOURCES) >= 5


def test_the_planner_defaults_and_bounds_are_the_sessions():
    spec = ErrorSpec()
    m = _model()
    assert m["pixel_sigma_px"] == spec.pixel_sigma_px == 0.2
    assert m["ahrs_bias_sigma_deg"] == spec.ahrs_bias_sigma_deg
    meta = {f.name: f.metadata for f in __import__("dataclasses").fields(ErrorSpec)}
    for name in ("pixel_sigma_px", "ahrs_bias_sigma_deg", "declination_sigma_deg"):
        assert LIMITS[name][:3] == (meta[name]["lo"], meta[name]["hi"], meta[name]["lo_open"])
