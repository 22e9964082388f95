"""Planning for the pod: one layout for every camera (each sees its minimum of points inside its frame with a
margin, a narrow camera a subset), the predicted 1-sigma of every camera and pair against pod_uncertainty on
observations built here by hand (another site and heading, the error model's own re-solving Jacobians),
the shared acquisitions, the session.toml and --camera inputs, the headings, the CLI."""

import json

import numpy as np
import pytest

from boresight.cli import main
from boresight.errors import InputError
from boresight.estimate.align import error_model_weighting
from boresight.estimate.observations import CameraObservations
from boresight.estimate.pod import PodCamera, pod_uncertainty
from boresight.estimate.predict import jacobians_with_axes
from boresight.formats.intrinsics import write_intrinsics
from boresight.geometry.attitude import M321
from boresight.geometry.camera import cam_to_pixel, pixel_to_cam
from boresight.geometry.geodesy import M_ned_ecef, geodetic_to_ecef
from boresight.planning.cameras import camera_from_fov, cameras_from_session
from boresight.planning.hangar import Hangar
from boresight.planning.pod import (
    MARGIN_PX,
    PlanCamera,
    headings_to_reach,
    plan_pod,
    pod_layout,
)
from boresight.planning.single import planning_inputs
from boresight.simulate import PAPER_CAMERAS

ANG = ("yaw", "pitch", "roll")
#: the paper's three cameras at their nominal (rounded) mountings: pan and colour 48.6 x 37.6 deg, IR 24 x 18 deg
PAPER_POD = tuple(PlanCamera(c.id, c.intrinsics(), tuple(float(round(a)) for a in c.ypr_deg)) for c in PAPER_CAMERAS)


def model(**kw):
    base = dict(hfov_deg=48.6, vfov_deg=37.6, ifov_deg=0.041, gps_sigma_mm=[3.0, 4.8], gps_ppm=0.0,
                ahrs_bias_sigma_deg=[0.1, 0.05, 0.05], declination_sigma_deg=0.05, pixel_sigma_px=0.2,
                camera_sigma_mm=[4.0, 4.0], ahrs_noise_sigma_deg=[0.0025, 0.0005, 0.0005])
    return planning_inputs(**{**base, **kw})["model"]


def pixels(cam, body_xyz):
    """The pinhole + distortion pixel of body-frame positions seen at the nominal mounting, computed here."""
    v = np.asarray(body_xyz, float) @ M321(*np.radians(cam.nominal_ypr_deg)).T
    return cam_to_pixel(v / np.linalg.norm(v, axis=-1, keepdims=True), cam.intrinsics)


@pytest.fixture(scope="module")
def layout():
    return pod_layout(PAPER_POD, distance_m=4.0, points=15, spread=0.8)


def test_every_camera_sees_its_minimum_inside_its_frame_with_a_margin(layout):
    xyz = np.array([[t["x_m"], t["y_m"], t["z_m"]] for t in layout["targets"]])
    for cam, view in zip(PAPER_POD, layout["cameras"]):
        assert view["id"] == cam.id and len(view["points"]) >= cam.min_points
        uv = pixels(cam, xyz)
        seen = np.array(view["points"]) - 1
        np.testing.assert_allclose(np.stack([view["u_px"], view["v_px"]], -1), uv[seen], atol=1e-9)
        W, H = cam.intrinsics.width, cam.intrinsics.height
        inside = lambda m: (uv[:, 0] >= m) & (uv[:, 0] <= W - 1 - m) & (uv[:, 1] >= m) & (uv[:, 1] <= H - 1 - m)  # noqa: E731
        assert inside(MARGIN_PX)[seen].all()
        # a position not listed is outside the frame (or within the target disc + margin of its edge)
        disc = cam.intrinsics.K[0, 0] * 0.075 / np.linalg.norm(xyz, axis=1)
        not_seen = np.setdiff1d(np.arange(len(xyz)), seen)
        assert not np.any(inside(MARGIN_PX + disc)[not_seen] & np.isfinite(uv[not_seen, 0]))
        assert [cam.id in t["seen_by"] for t in layout["targets"]] == [i in seen for i in range(len(xyz))]


def test_the_widest_camera_gets_its_grid_and_the_narrow_ir_camera_a_subset_spread_over_its_frame(layout):
    designed = [t["designed_for"] for t in layout["targets"]]
    assert layout["reference_camera"] == "pan" and designed[:15] == ["pan"] * 15
    # the 5 x 3 grid: 5 azimuths per row on the plane 4 m along pan's axis, in the carrying order (snake)
    by_id = {c["id"]: c for c in layout["cameras"]}
    pan_grid = np.array([[t["x_m"], t["y_m"], t["z_m"]] for t in layout["targets"][:15]])
    along = pan_grid @ PAPER_POD[0].M_cam_body[0]
    np.testing.assert_allclose(along, 4.0, atol=1e-12)
    assert by_id["pan"]["points"][:15] == list(range(1, 16))
    # pan's grid leaves the IR camera 3 points on one line: the IR camera gets a grid of its own (8 = its aim,
    # ceil(15 sqrt(area ratio))), seen by the visible cameras too
    assert 0 < designed.count("ir") <= 8 and by_id["ir"]["added"] and not by_id["colour"]["added"]
    ir = by_id["ir"]
    assert len(ir["points"]) >= 8 and set(ir["points"]) < set(by_id["pan"]["points"])
    extent = np.ptp(np.stack([ir["u_px"], ir["v_px"]], -1), axis=0) / [ir["width"], ir["height"]]
    assert np.all(extent >= 0.4)
    # the table's distance / azimuth / elevation are those of x, y, z
    for t in layout["targets"]:
        x, y, z = t["x_m"], t["y_m"], t["z_m"]
        assert t["distance_m"] == pytest.approx(np.sqrt(x * x + y * y + z * z))
        assert t["azimuth_deg"] == pytest.approx(np.degrees(np.arctan2(y, x)))
        assert t["elevation_deg"] == pytest.approx(np.degrees(np.arctan2(-z, np.hypot(x, y))))


def test_a_larger_minimum_gets_more_points():
    cams = [PAPER_POD[0], PlanCamera("ir", PAPER_POD[2].intrinsics, PAPER_POD[2].nominal_ypr_deg, min_points=12)]
    lay = pod_layout(cams, distance_m=4.0, points=15)
    assert len(lay["cameras"][1]["points"]) >= 12 and lay["cameras"][1]["aim"] == 12


def test_a_camera_that_cannot_see_its_minimum_is_refused():
    with pytest.raises(InputError, match="spread"):
        pod_layout([camera_from_fov("a", 40, 30, 0.05), camera_from_fov("b", 20, 15, 0.05, min_points=6)],
                   distance_m=4.0, points=15, spread=1.0)


# ------------------------------------------------------------------------------------------- predictions

def enu_covariance_ecef(h, v, lat, lon):
    """diag(h^2, h^2, v^2) in East-North-Up, in ECEF axes (the unit vectors written out here)."""
    s, c = np.sin, np.cos
    E = np.array([-s(lon), c(lon), 0.0])
    N = np.array([-s(lat) * c(lon), -s(lat) * s(lon), c(lat)])
    U = np.array([c(lat) * c(lon), c(lat) * s(lon), s(lat)])
    return h * h * (np.outer(E, E) + np.outer(N, N)) + v * v * np.outer(U, U)


def hand_built_pod(cams, lay, m, *, lat_deg=41.1, lon_deg=14.2, heading_deg=123.4):
    """PodCameras of the layout's positions built here: another site and heading (the aircraft level),
    the survey and target covariances in ECEF from their ENU sigmas, the error-model weighting and the
    error model's own (re-solving) Jacobians."""
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    origin = geodetic_to_ecef(lat, lon, 70.0)
    M_ecef_body = (M321(np.radians(heading_deg), 0.0, 0.0) @ M_ned_ecef(lat, lon)).T
    xyz = np.array([[t["x_m"], t["y_m"], t["z_m"]] for t in lay["targets"]])
    out = []
    for cam, view in zip(cams, lay["cameras"]):
        idx = np.array(view["points"]) - 1
        uv, M, n = pixels(cam, xyz[idx]), cam.M_cam_body, len(idx)
        obs = CameraObservations(
            camera_id=cam.id, acquisition_ids=tuple(f"T{i}" for i in idx), uv_px=uv,
            b_cam=pixel_to_cam(uv, cam.intrinsics),
            target_ecef_m=origin + xyz[idx] @ M_ecef_body.T,
            target_cov_ecef_m2=np.broadcast_to(enu_covariance_ecef(*m["target_sigma_m"], lat, lon), (n, 3, 3)),
            camera_ecef_m=origin, camera_cov_ecef_m2=enu_covariance_ecef(*m["camera_sigma_m"], lat, lon),
            ypr_body_ned_rad=np.tile([np.radians(heading_deg), 0.0, 0.0], (n, 1)),
            ypr_noise_sigma_rad=np.tile(np.radians(m["ahrs_noise_sigma_deg"]), (n, 1)), lat_rad=lat, lon_rad=lon,
            intrinsics=cam.intrinsics, declination_sigma_deg=m["declination_sigma_deg"],
            ahrs_bias_sigma_deg=m["ahrs_bias_sigma_deg"], pixel_sigma_px=m["pixel_sigma_px"])
        obs = error_model_weighting(obs, M)
        out.append(PodCamera(cam.id, obs, M, *jacobians_with_axes(obs, M)))
    return pod_uncertainty(out)


def test_predictions_equal_pod_uncertainty_on_hand_built_observations(layout):
    m = model()
    pod = plan_pod(PAPER_POD, m, distance_m=4.0, points=15)
    ref = hand_built_pod(PAPER_POD, pod, m)
    for k, c in enumerate(pod["cameras"]):
        sd = np.sqrt(np.diag(ref.covariance_deg2))[3 * k:3 * k + 3]
        np.testing.assert_allclose([c["sigma_deg"][a] for a in ANG], sd, rtol=1e-4)
    assert [(r["from"], r["to"]) for r in pod["relative"]] == [(r.from_id, r.to_id) for r in ref.relative]
    for r, q in zip(pod["relative"], ref.relative):
        np.testing.assert_allclose([r["sigma_deg"][a] for a in ANG], np.sqrt(np.diag(q.covariance_deg2)), rtol=1e-4)
    # yaw is dominated by the AHRS heading bias and the declination, common to every camera: they cancel
    yaw = {c["id"]: c["sigma_deg"]["yaw"] for c in pod["cameras"]}
    for r in pod["relative"]:
        assert r["sigma_deg"]["yaw"] < 0.75 * min(yaw[r["from"]], yaw[r["to"]])


def test_a_position_is_one_acquisition_for_every_camera_that_sees_it():
    # two identical cameras, only per-acquisition errors (target GPS, AHRS window noise): they see the same
    # errors, so the relative rotation is exact; drawn independently it would be sqrt(2) x each camera's
    cams = [camera_from_fov("a", 40, 30, 0.05), camera_from_fov("b", 40, 30, 0.05)]
    m = model(camera_sigma_mm=0.0, pixel_sigma_px=0.0, ahrs_bias_sigma_deg=0.0, declination_sigma_deg=0.0)
    pod = plan_pod(cams, m, distance_m=4.0, points=12)
    each = min(c["sigma_deg"]["pitch"] for c in pod["cameras"])
    assert each > 0.01
    assert max(pod["relative"][0]["sigma_deg"].values()) < 1e-6 * each


def test_headings_reach_the_target_like_the_closed_form():
    # level camera: the heading bias passes 1:1 into yaw; k headings give sqrt(b^2 / k + rest^2)
    m = model(ahrs_bias_sigma_deg=[0.2, 0.0, 0.0])
    pod = plan_pod(PAPER_POD[:1], m, distance_m=4.0, points=15, required_yaw_sigma_deg=0.1)
    h = pod["cameras"][0]["headings"]
    sigma, rest = h["sigma_yaw_deg"], np.sqrt(h["sigma_yaw_deg"] ** 2 - 0.2 ** 2)
    assert h["heading_part_deg"] == pytest.approx(0.2, rel=1e-6)
    assert pod["cameras"][0]["sigma_deg"]["yaw"] == pytest.approx(sigma)
    assert h["floor_deg"] == pytest.approx(rest, rel=1e-6)
    k = int(np.ceil(0.2 ** 2 / (0.1 ** 2 - rest ** 2)))
    assert h["headings"] == k and np.sqrt(0.04 / k + rest ** 2) <= 0.1 < np.sqrt(0.04 / (k - 1) + rest ** 2)
    np.testing.assert_allclose(h["sigma_yaw_by_headings_deg"][:3], np.sqrt(0.04 / np.arange(1, 4) + rest ** 2))
    from boresight.planning.pod import pod_cameras
    pc = pod_cameras(PAPER_POD[:1], pod, m)[0]
    assert headings_to_reach(pc.observations, pc.J_euler, 0.9 * rest)["headings"] is None     # below the floor
    assert headings_to_reach(pc.observations, pc.J_euler, 2 * sigma)["headings"] == 1


# ------------------------------------------------------------------------------------------- inputs, CLI

def planning_session(folder, *, missing_intrinsics=False):
    """A session.toml before the test (no data files yet) with the paper's pan and IR cameras."""
    folder.mkdir(parents=True, exist_ok=True)
    for cam in (PAPER_POD[0], PAPER_POD[2]):
        if not (missing_intrinsics and cam.id == "ir"):
            write_intrinsics(folder / "intrinsics" / f"{cam.id}.yaml", cam.intrinsics)
    (folder / "session.toml").write_text(
        'name = "plan"\ntime_scale = "GPST"\n\n[ahrs]\nfile = "ahrs.csv"\nheading_reference = "true"\n\n'
        '[target]\nfile = "gnss/target.pos"\n\n'
        '[[cameras]]\nid = "pan"\nintrinsics = "intrinsics/pan.yaml"\nposition = "gnss/pan.pos"\n'
        'nominal_ypr_deg = [-4.0, 0.0, -1.0]\n\n'
        '[[cameras]]\nid = "ir"\nintrinsics = "intrinsics/ir.yaml"\nposition = "gnss/ir.pos"\n'
        'nominal_ypr_deg = [1.0, 0.0, -1.0]\n\n'
        '[errors]\npixel_sigma_px = 0.3\nahrs_bias_sigma_deg = [0.1, 0.05, 0.05]\n\n[quality]\nmin_points = 4\n')
    return folder


def test_cameras_and_errors_from_a_session_toml(tmp_path):
    cams, errors = cameras_from_session(planning_session(tmp_path / "s") / "session.toml")
    assert [c.id for c in cams] == ["pan", "ir"] and [c.min_points for c in cams] == [4, 4]
    assert cams[1].nominal_ypr_deg == (1.0, 0.0, -1.0)
    np.testing.assert_allclose(cams[1].intrinsics.K, PAPER_POD[2].intrinsics.K, rtol=1e-12)
    assert errors["pixel_sigma_px"] == 0.3 and errors["ahrs_bias_sigma_deg"] == (0.1, 0.05, 0.05)
    assert errors["declination_sigma_deg"] == 0.0          # a true heading: no declination applied
    with pytest.raises(InputError, match=r"session.toml:\d+: cameras\[1\]\.intrinsics: .*not found"):
        cameras_from_session(planning_session(tmp_path / "m", missing_intrinsics=True))
    toml = tmp_path / "s" / "session.toml"                    # a nominal is optional to a solve, not to a plan
    toml.write_text(toml.read_text().replace("nominal_ypr_deg = [1.0, 0.0, -1.0]\n", "nominal_sigma_deg = 5.0\n"))
    with pytest.raises(InputError, match=r"session.toml:\d+: cameras\[1\]: planning needs .*nominal_ypr_deg"):
        cameras_from_session(toml)


def test_cli_plan_for_the_pod_of_a_session(tmp_path, capsys):
    folder = planning_session(tmp_path / "s")
    out = tmp_path / "plan.json"
    base = ["plan", "--session", str(folder), "--gps-sigma-mm", "3", "4.8", "--required-yaw-sigma-deg", "0.08"]
    assert main(base + ["--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "target positions to mark" in text and "ir from pan" in text
    assert text.index("pod plan:") < text.index("IFOV length [m]")      # the pod's answer first
    assert "session(s) on different headings" in text
    result = json.loads(out.read_text())
    pod = result["pod"]
    assert [c["id"] for c in pod["cameras"]] == ["pan", "ir"] and all(len(c["points"]) >= 4 for c in pod["cameras"])
    assert set(pod["targets"][0]) == {"point", "designed_for", "distance_m", "azimuth_deg", "elevation_deg", "x_m",
                                      "y_m", "z_m", "seen_by", "height_above_floor_m"}
    assert result["hangar"] == {"floor_m": 1.5, "target_height_m": [0.3, 3.0], "room_m": 20.0, "stated": []}
    assert set(pod["relative"][0]) >= {"from", "to", "sigma_deg"}
    assert [h["id"] for h in result["headings"]] == ["pan", "ir"]
    # the session's [errors] pixel 0.3 px is used; an option given wins over it
    pan = PAPER_POD[0]
    ref = plan_pod([PlanCamera("pan", pan.intrinsics, (-4.0, 0.0, -1.0), 4), PlanCamera(
        "ir", PAPER_POD[2].intrinsics, (1.0, 0.0, -1.0), 4)], planning_inputs(
        hfov_deg=48.6, vfov_deg=37.6, ifov_deg=0.041, gps_sigma_mm=[3, 4.8], gps_ppm=0, pixel_sigma_px=0.3,
        ahrs_bias_sigma_deg=[0.1, 0.05, 0.05])["model"], distance_m=pod["distance_m"], points=15, hangar=Hangar())
    assert pod["cameras"][1]["sigma_deg"]["roll"] == pytest.approx(ref["cameras"][1]["sigma_deg"]["roll"], rel=1e-9)
    assert main(base + ["--pixel-sigma-px", "1.0", "--layout-distance-m", str(pod["distance_m"]), "--json",
                        str(out)]) == 0
    roll = json.loads(out.read_text())["pod"]["cameras"][1]["sigma_deg"]["roll"]
    assert roll > 1.5 * ref["cameras"][1]["sigma_deg"]["roll"]


def test_cli_plan_for_cameras_given_on_the_command_line(tmp_path):
    out = tmp_path / "plan.json"
    assert main(["plan", "--camera", "vis", "48.6", "37.6", "0.041", "--camera", "ir", "24", "18", "0.075", "1", "0",
                 "-1", "--gps-sigma-mm", "3", "--min-points", "5", "--json", str(out)]) == 0
    pod = json.loads(out.read_text())["pod"]
    assert pod["reference_camera"] == "vis" and min(len(c["points"]) for c in pod["cameras"]) >= 5
    assert pod["cameras"][1]["nominal_ypr_deg"] == [1.0, 0.0, -1.0]


@pytest.mark.parametrize("argv,field", [
    (["--session", "S", "--fov-deg", "40", "30", "--ifov-deg", "0.05"], "--fov-deg"),
    (["--camera", "a", "40", "30"], "--camera"),
    (["--camera", "a", "40", "30", "0.05", "--camera", "a", "20", "15", "0.05"], "--camera"),
    (["--camera", "a", "240", "30", "0.05"], "--camera"),
    (["--fov-deg", "40", "30"], "--fov-deg"),
])
def test_cli_plan_refuses_bad_pod_input(tmp_path, capsys, argv, field):
    argv = [str(planning_session(tmp_path / "s")) if a == "S" else a for a in argv]
    assert main(["plan", *argv, "--gps-sigma-mm", "3"]) == 2
    err = capsys.readouterr().err
    assert field in err and len(err.strip().splitlines()) == 1


def test_gps_sigma_is_required_unless_the_session_gives_it(tmp_path, capsys):
    folder = planning_session(tmp_path / "s")
    assert main(["plan", "--session", str(folder)]) == 2
    assert "--gps-sigma-mm" in capsys.readouterr().err
    toml = folder / "session.toml"
    toml.write_text(toml.read_text().replace("[errors]\n", "[errors]\ntarget_sigma_m = 0.004\n"))
    out = tmp_path / "p.json"
    assert main(["plan", "--session", str(folder), "--json", str(out)]) == 0
    assert json.loads(out.read_text())["target_sigma_hv_m"] == pytest.approx([0.004, 0.004])


def test_report_tables_and_figures_of_the_pod(layout):
    # the planning report's pod section (boresight.reports.planning_report), drawn from a pod plan
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from boresight.reports import planning_report as R

    pod = plan_pod(PAPER_POD, model(), distance_m=4.0, points=15, required_yaw_sigma_deg=0.08)
    html = R.pod_layout_html(pod)
    assert html.count("<tr data-point=") == len(pod["targets"]) and 'data-point="23"' in html
    sigma = R.pod_sigma_html(pod)
    assert sigma.count("<tr data-row=") == 3 + 3 and 'data-row="ir from pan"' in sigma
    fig = R.plot_camera_views(pod)
    shown = [a for a in fig.axes if a.get_visible() and a.get_title()]
    assert [a.get_title().split(":")[0] for a in shown] == ["pan", "colour", "ir"]
    assert [len(a.collections) for a in shown] == [len(c["points"]) for c in pod["cameras"]]
    plt.close(fig)
    heads = R.headings_html([{"id": c["id"], "headings": c["headings"]} for c in pod["cameras"]])
    assert heads.count("<li>") == 3 and "re-levelled" in heads


def test_a_target_disc_is_seen_only_inside_the_frame_by_its_own_size():
    """The frame margin of a target at range r is MARGIN_PX + f * diameter / 2 / r px (f = 1 / IFOV rad)."""
    from boresight.planning.pod import ANTENNA_DIAMETER_M, MARGIN_PX, camera_view

    cam = camera_from_fov("ir", 24.0, 18.0, 0.08, (0.0, 0.0, 0.0))
    f, r = cam.intrinsics.K[0, 0], 4.0
    cx = cam.intrinsics.K[0, 2]
    for diameter in (None, 0.6):
        margin = MARGIN_PX + f * (ANTENNA_DIAMETER_M if diameter is None else diameter) / 2 / r
        # two targets on the frame's left edge side, 1 px inside and 1 px outside that margin (v at the centre)
        u = np.array([margin + 1.0, margin - 1.0])
        b = pixel_to_cam(np.stack([u, np.full(2, cam.intrinsics.K[1, 2])], -1), cam.intrinsics)
        _, seen = camera_view(cam, r * b / np.linalg.norm(b, axis=-1, keepdims=True), diameter)
        assert seen.tolist() == [True, False], (diameter, margin, cx)


def test_the_plan_takes_the_sessions_target_diameter(tmp_path):
    from boresight.cli.plan_inputs import plan_parameters
    from boresight.planning.single import plan

    folder = planning_session(tmp_path / "s")
    toml = folder / "session.toml"
    assert "target_diameter_m" not in plan_parameters(session=folder, gps_sigma_mm=[3.0])
    toml.write_text(toml.read_text().replace('[target]\nfile = "gnss/target.pos"\n',
                                             '[target]\nfile = "gnss/target.pos"\ndiameter_m = 0.9\n'))
    params = plan_parameters(session=folder, gps_sigma_mm=[3.0], points=[24])
    assert params["target_diameter_m"] == 0.9
    # the widest camera alone: a 0.9 m disc at 4 m needs 8 + f 0.45 / 4 ~ 165 px of margin, more than the
    # 126 px the grid leaves at its edge, so its edge positions are not seen; the 0.15 m disc's 34 px are
    pan = [c for c in params["cameras"] if c["id"] == "pan"]
    stated = plan(**{**params, "cameras": pan, "layout_distance_m": 4.0})["pod"]["cameras"][0]
    default = plan(**{**params, "cameras": pan, "layout_distance_m": 4.0, "target_diameter_m": None})
    assert len(stated["points"]) < len(default["pod"]["cameras"][0]["points"]) == 24
