"""One camera's alignment (``boresight.estimate.align``) on simulated sessions whose target pixels are
picked (pixels.csv: no image processing), against independent authorities: scipy's
``Rotation.align_vectors`` (Wahba's problem) for the equal-weight estimate and its leave-one-out
influence, the azimuth/elevation of the measured and predicted lines of sight computed here, and the
quality rules as docs/session-format.md states them (outliers worst first, refusals below ``min_points``,
for bunched or collinear points and far from ``nominal_ypr_deg``)."""

import dataclasses
import re
import shutil

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from boresight.errors import SolveError
from boresight.estimate.pipeline import solve_session
from boresight.geometry.attitude import ANGLES
from boresight.geometry.camera import pixel_to_cam
from boresight.simulate import simulate_session

CAM = "pan"


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    folder = tmp_path_factory.mktemp("a") / "s"
    truth = simulate_session(folder, preset="paper", seed=3, camera_ids=(CAM,), blank_images=True)
    return folder, truth


def write_pixels(folder, truth, shift=None, keep=None):
    """pixels.csv with the true pixels (``shift``: {acquisition: (du, dv)} added; ``keep``: only these)."""
    rows = ["acquisition,camera,u_px,v_px"]
    for acq in truth["acquisitions"]:
        img = acq["images"].get(CAM)
        if img and (keep is None or acq["id"] in keep):
            du, dv = (shift or {}).get(acq["id"], (0.0, 0.0))
            rows.append(f"{acq['id']},{CAM},{img['u_px'] + du:.6f},{img['v_px'] + dv:.6f}")
    (folder / "pixels.csv").write_text("\n".join(rows) + "\n")


@pytest.fixture
def session(sim, tmp_path):
    """A copy of the simulated session to edit: equal weights (the paper's q-method) unless changed."""
    folder, truth = sim
    dst = shutil.copytree(folder, tmp_path / "s")
    write_pixels(dst, truth)
    set_toml(dst, "[solve]", 'weights = "equal"')
    return dst, truth


def set_toml(folder, section, line):
    toml = folder / "session.toml"
    text = toml.read_text()
    text = text.replace(f"{section}\n", f"{section}\n{line}\n", 1) if f"{section}\n" in text else \
        text + f"\n{section}\n{line}\n"
    toml.write_text(text)


def solve(folder):
    return solve_session(folder, uncertainty=False).cameras[CAM].alignment


def vectors(a):
    """(b_cam, r_body) of the used points, b_cam from the pixels as the camera model gives them."""
    p = a.points[a.points["used"].astype(bool)]
    b = pixel_to_cam(p[["u_px", "v_px"]].to_numpy(float), a.observations.intrinsics)
    return b, np.stack(p["r_body"].to_numpy())


def ypr_deg(M_cam_body):
    """The 3-2-1 angles of the paper's Eq. (2): M_cam_body = R_x(roll) R_y(pitch) R_z(yaw) maps body vectors
    into the camera frame, so it is the transpose of the active rotation of body axes into camera axes,
    whose intrinsic Z-Y'-X'' angles scipy gives."""
    return Rotation.from_matrix(np.asarray(M_cam_body).T).as_euler("ZYX", degrees=True)


def test_the_equal_weight_estimate_is_wahbas_solution(session):
    a = solve(session[0])
    b, r = vectors(a)
    R, _ = Rotation.align_vectors(b, r)               # R maps r_body onto b_cam: M_cam_body
    np.testing.assert_allclose(a.M_cam_body, R.as_matrix(), atol=1e-9)
    np.testing.assert_allclose(a.ypr_deg, ypr_deg(R.as_matrix()), atol=1e-7)


def test_residuals_are_measured_minus_predicted_in_azimuth_and_elevation(session):
    a = solve(session[0])
    b, r = vectors(a)
    pred = r @ a.M_cam_body.T
    az = lambda v: np.arctan2(v[:, 1], v[:, 0])                                        # noqa: E731
    el = lambda v: np.arctan2(-v[:, 2], np.hypot(v[:, 0], v[:, 1]))                    # noqa: E731
    p = a.points[a.points["used"].astype(bool)]
    np.testing.assert_allclose(p["d_azimuth_deg"], np.degrees(az(b) - az(pred)), atol=1e-9)
    np.testing.assert_allclose(p["d_elevation_deg"], np.degrees(el(b) - el(pred)), atol=1e-9)
    angle = np.degrees(np.arccos(np.clip(np.sum(b * pred, axis=1), -1, 1)))
    np.testing.assert_allclose(p["residual_deg"], angle, atol=1e-6)
    assert a.rms_deg == pytest.approx(np.sqrt(np.mean(angle ** 2)), rel=1e-6)
    assert a.rms_deg > 0                                    # the simulator's GPS/AHRS noise is in the data


def test_influence_is_the_leave_one_out_change_of_wahbas_solution(session):
    a = solve(session[0])
    b, r = vectors(a)
    full = ypr_deg(Rotation.align_vectors(b, r)[0].as_matrix())
    p = a.points[a.points["used"].astype(bool)]
    for k, infl in enumerate(p["influence_deg"]):
        keep = np.arange(len(b)) != k
        loo = ypr_deg(Rotation.align_vectors(b[keep], r[keep])[0].as_matrix())
        np.testing.assert_allclose(infl, loo - full, atol=1e-7)
    assert np.abs(np.stack(p["influence_deg"])).max() > 1e-4


def test_a_gross_point_is_rejected_first_and_the_rest_solved_without_it(session):
    folder, truth = session
    ids = [x["id"] for x in truth["acquisitions"] if x["images"].get(CAM)]
    bad = ids[len(ids) // 2]
    write_pixels(folder, truth, shift={bad: (25.0, -10.0)})
    a = solve(folder)
    p = a.points.set_index("acquisition")
    assert not p.loc[bad, "used"] and p.loc[bad, "reasons"][0].code == "outlier"
    assert p.loc[bad, "reasons"][0].get("value") > p.loc[bad, "reasons"][0].get("limit") == 4.0
    assert "outlier" in p.loc[bad, "reason"]
    assert p.drop(index=bad)["used"].all()                  # one bad point does not take good ones with it
    b, r = vectors(a)
    np.testing.assert_allclose(a.M_cam_body, Rotation.align_vectors(b, r)[0].as_matrix(), atol=1e-9)
    assert np.isnan(p.loc[bad, "normalised_residual"]) and p.loc[bad, "residual_deg"] > 0.5


@pytest.mark.slow
def test_the_outlier_threshold_is_the_stated_one(session):
    # with the threshold at the largest normalised residual of the clean solve nothing goes; just below it,
    # the worst point goes
    folder, _ = session
    z = solve(folder).points["normalised_residual"].dropna()
    set_toml(folder, "[quality]", f"outlier_sigma = {float(z.max())!r}")       # exactly the largest: kept
    assert solve(folder).points["used"].all()
    (folder / "session.toml").write_text((folder / "session.toml").read_text().replace(
        f"outlier_sigma = {float(z.max())!r}", f"outlier_sigma = {z.max() * 0.999:.12g}"))
    assert (~solve(folder).points["used"].astype(bool)).sum() >= 1


def test_too_few_points_refuse_the_camera(session):
    folder, truth = session
    n = sum(1 for x in truth["acquisitions"] if x["images"].get(CAM))
    set_toml(folder, "[quality]", f"min_points = {n + 1}")
    with pytest.raises(SolveError, match=rf"only {n} usable points \(need {n + 1}"):
        solve(folder)


def test_bunched_and_collinear_points_refuse_the_camera(session):
    folder, truth = session
    acq = [x for x in truth["acquisitions"] if x["images"].get(CAM)]
    uv = np.array([[x["images"][CAM]["u_px"], x["images"][CAM]["v_px"]] for x in acq])
    # the three points nearest the image centre row: nearly on one line (the targets lie on a grid)
    row = np.argsort(np.abs(uv[:, 1] - np.median(uv[:, 1])))[:3]
    write_pixels(folder, truth, keep={acq[i]["id"] for i in row})
    with pytest.raises(SolveError, match="line"):
        solve(folder)
    set_toml(folder, "[quality]", "min_point_spread_deg = 80")
    write_pixels(folder, truth)
    with pytest.raises(SolveError, match="bunched|spread"):
        solve(folder)


def test_a_solution_far_from_the_stated_nominal_is_refused(session):
    folder, truth = session
    t = truth["cameras"][CAM]
    toml = folder / "session.toml"
    text = toml.read_text()
    nominal = re.search(r"nominal_ypr_deg = \[[^\]]*\]", text).group(0)
    far = f"nominal_ypr_deg = [{t['yaw_deg'] + 12:.3f}, {t['pitch_deg']:.3f}, {t['roll_deg']:.3f}]"
    toml.write_text(text.replace(nominal, far))
    with pytest.raises(SolveError, match="nominal") as e:
        solve(folder)
    set_toml(folder, "[quality]", "max_nominal_deviation_deg = 12.5")
    a = solve(folder)
    assert dict(zip(ANGLES, a.ypr_deg))["yaw"] == pytest.approx(t["yaw_deg"], abs=0.5)
    # the refusal names the estimate it refused, angle by angle, and how far it is
    y, p, r = a.ypr_deg
    stated = [round(t["yaw_deg"] + 12, 3), round(t["pitch_deg"], 3), round(t["roll_deg"], 3)]      # as written
    M_nom = Rotation.from_euler("ZYX", stated, degrees=True).as_matrix().T
    dev = np.degrees(Rotation.from_matrix(a.M_cam_body @ M_nom.T).magnitude())
    assert f"yaw {y:.2f}, pitch {p:.2f}, roll {r:.2f} deg" in str(e.value) and f"{dev:.1f} deg from" in str(e.value)


def test_the_error_model_estimate_minimises_the_weighted_residuals(sim, tmp_path):
    # the default estimator: the generalised least squares with each point's residual covariance C_i (the
    # error model's per-point sources at the equal-weight start) -- checked against scipy's least_squares
    # of sum_i e_i^T C_i^-1 e_i, e_i = E_i (b_i - M r_i)
    from scipy.optimize import least_squares

    from boresight.estimate.error_model import point_covariances, tangent_basis
    from boresight.estimate.qmethod import q_method

    folder, truth = sim
    dst = shutil.copytree(folder, tmp_path / "s")
    write_pixels(dst, truth)
    a = solve(dst)                                                      # the session's default weights
    obs = a.observations
    assert obs.information is not None and obs.weights is not None
    b, r = obs.b_cam, obs.r_body()
    M0 = q_method(b, r)
    L = np.linalg.cholesky(np.linalg.inv(point_covariances(dataclasses.replace(obs, information=None), M0)))
    E = tangent_basis(b)

    def whitened(phi):
        e = np.einsum("nai,ni->na", E, b - r @ (Rotation.from_rotvec(phi).as_matrix() @ M0).T)
        return np.einsum("nba,nb->na", L, e).ravel()
    phi = least_squares(whitened, np.zeros(3), xtol=1e-15, ftol=1e-15, gtol=1e-15).x
    np.testing.assert_allclose(a.M_cam_body, Rotation.from_rotvec(phi).as_matrix() @ M0, atol=1e-9)
    equal = solve_session(dst, uncertainty=False, weights="equal").cameras[CAM].alignment
    assert np.abs(np.array(a.ypr_deg) - equal.ypr_deg).max() > 1e-5      # deg: the weighting matters


def _reject_noisiest_window(folder):
    """[quality] ahrs_max_std_deg set between the largest and second-largest heading std of the windows that
    have an image of the camera: exactly one is rejected by the gate. Returns its id."""
    from boresight.estimate.windows import acquisition_table
    from boresight.formats.session import load_session

    session = load_session(folder)
    acq = acquisition_table(session)
    acq = acq[session.acquisitions[CAM].astype(str).to_numpy() != ""]
    std = acq["heading_std_deg"].to_numpy()
    order = np.argsort(std)
    limit = float((std[order[-1]] + std[order[-2]]) / 2)
    set_toml(folder, "[quality]", f"ahrs_max_std_deg = [{limit!r}, 90.0, 90.0]")
    return acq["id"].iloc[order[-1]]


@pytest.mark.slow
def test_a_window_rejected_by_its_gates_stays_out_with_its_reason(session):
    folder, _ = session
    bad = _reject_noisiest_window(folder)
    a = solve(folder)
    p = a.points.set_index("acquisition")
    assert not p.loc[bad, "used"] and p.loc[bad, "reasons"][0].code == "ahrs_std"
    assert p.drop(index=bad)["used"].all() and a.n_used == len(p) - 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.rms_deg = 0.0
    # and a refusal lists it: one point fewer than min_points
    set_toml(folder, "[quality]", f"min_points = {len(p)}")
    with pytest.raises(SolveError, match=rf"only {len(p) - 1} usable points .*rejected 1.*{bad}.*std"):
        solve(folder)


def test_the_camera_position_estimated_with_the_survey_as_its_prior(session):
    # one target distance: the images hardly see the position, so the estimate stays near the survey
    folder, _ = session
    a = solve_session(folder, uncertainty=False, estimate_position=True).cameras[CAM].alignment
    obs = a.observations
    assert obs.estimate_position and obs.camera_estimate_ecef_m is not None
    sigma = np.sqrt(np.diag(obs.camera_cov_ecef_m2))
    assert np.all(np.abs(obs.camera_estimate_ecef_m - obs.camera_ecef_m) < 4 * sigma)


def test_outliers_removed_before_a_refusal_are_listed_with_their_reason(session):
    folder, truth = session
    ids = [x["id"] for x in truth["acquisitions"] if x["images"].get(CAM)]
    write_pixels(folder, truth, shift={ids[2]: (30.0, 0.0), ids[-3]: (-30.0, 0.0)})   # azimuth: RTK sd is 2x in height
    set_toml(folder, "[quality]", f"min_points = {len(ids) - 1}")
    with pytest.raises(SolveError, match=rf"only {len(ids) - 2} usable points .*rejected 2.*outlier") as e:
        solve(folder)
    assert ids[2] in str(e.value) and ids[-3] in str(e.value)


def test_a_pixel_without_a_line_of_sight_has_no_residual(session):
    # the target's epochs of one window all float: that point has a pixel but no GPS line of sight; its
    # residuals are NaN (not computed from a placeholder) and it is not used
    from boresight.formats.rtklib import read_pos, write_pos

    folder, truth = session
    acq = next(x for x in truth["acquisitions"] if x["images"].get(CAM))
    pos = read_pos(folder / "gnss" / "target.pos").epochs
    t = pos["time"].to_numpy()
    inside = (t >= np.datetime64(acq["start"])) & (t <= np.datetime64(acq["end"]))
    assert inside.any()
    Q = pos["Q"].to_numpy().copy()
    Q[inside] = 2
    cov = read_pos(folder / "gnss" / "target.pos").cov_ecef_m2
    write_pos(folder / "gnss" / "target.pos", t, pos[["x_m", "y_m", "z_m"]].to_numpy(), Q, 12, cov, layout="xyz")
    a = solve(folder)
    p = a.points.set_index("acquisition")
    assert not p.loc[acq["id"], "used"] and p.loc[acq["id"], "reasons"][0].code == "no_fixed_epoch"
    assert np.isnan(p.loc[acq["id"], ["residual_deg", "d_azimuth_deg", "d_elevation_deg"]].to_numpy(float)).all()
    assert np.isfinite(p.drop(index=acq["id"])["residual_deg"]).all()


@pytest.mark.parametrize("n, has_influence", [(4, True), (3, False)])
def test_influence_needs_more_than_three_points(session, n, has_influence):
    folder, truth = session
    acq = [x for x in truth["acquisitions"] if x["images"].get(CAM)]
    uv = np.array([[x["images"][CAM]["u_px"], x["images"][CAM]["v_px"]] for x in acq])
    corners = [int(np.argmin(s @ uv.T)) for s in ([1, 1], [-1, 1], [1, -1], [-1, -1])][:n]   # spread out
    write_pixels(folder, truth, keep={acq[i]["id"] for i in corners})
    set_toml(folder, "[quality]", "min_points = 3")
    pts = solve(folder).points
    infl = np.stack(pts["influence_deg"])
    used = pts["used"].to_numpy(bool)
    assert used.sum() == n and np.isnan(infl[~used]).all()
    assert np.isfinite(infl[used]).all() if has_influence else np.isnan(infl[used]).all()


def test_the_error_model_influence_is_the_leave_one_out_of_the_weighted_estimate(sim, tmp_path):
    from boresight.estimate.error_model import tangent_basis
    from boresight.estimate.qmethod import q_method, refine_gls

    folder, truth = sim
    dst = shutil.copytree(folder, tmp_path / "s")
    write_pixels(dst, truth)
    a = solve(dst)
    obs = a.observations
    b, r = obs.b_cam, obs.r_body()
    full = ypr_deg(a.M_cam_body)
    p = a.points[a.points["used"].astype(bool)]
    for k, infl in enumerate(p["influence_deg"]):
        keep = np.arange(obs.n) != k
        M_k = refine_gls(q_method(b[keep], r[keep], obs.weights[keep]), b[keep], r[keep], tangent_basis(b[keep]),
                         obs.information[keep])
        np.testing.assert_allclose(infl, ypr_deg(M_k) - full, atol=1e-7)


@pytest.mark.slow
def test_auto_estimates_the_position_only_with_targets_at_two_distances(session, tmp_path):
    folder, _ = session
    one = solve_session(folder, uncertainty=False, estimate_position="auto").cameras[CAM].alignment
    assert not one.observations.estimate_position                        # one distance: survey kept
    two = tmp_path / "two"
    simulate_session(two, preset="two-distance", seed=2, camera_ids=(CAM,), blank_images=True)
    truth = __import__("json").loads((two / "truth.json").read_text())
    write_pixels(two, truth)
    a = solve_session(two, uncertainty=False, estimate_position="auto").cameras[CAM].alignment
    assert a.observations.estimate_position and a.observations.camera_estimate_ecef_m is not None
    assert np.isfinite(a.points["residual_deg"]).all()                    # from the estimated centre


def test_estimating_the_position_needs_the_surveys_covariance(session):
    folder, _ = session
    set_toml(folder, "[errors]", "camera_sigma_m = 0.0")
    from boresight.errors import InputError
    with pytest.raises(InputError, match="estimating the camera position needs the survey's covariance") as e:
        solve_session(folder, uncertainty=False, estimate_position=True)
    assert e.value.field == "estimate_position"


def test_headings_logged_in_radians_are_named_in_the_refusal(session):
    import pandas as pd

    folder, _ = session
    ahrs = pd.read_csv(folder / "ahrs.csv")
    ahrs["heading_deg"] = np.radians(ahrs["heading_deg"])
    ahrs.to_csv(folder / "ahrs.csv", index=False)
    with pytest.raises(SolveError, match=r"ahrs.csv heading_deg values all lie in \d\.\d\d \.\. \d\.\d\d: "
                                         r"heading given in radians instead of degrees\?"):
        solve(folder)


def test_the_point_spread_in_the_gnomonic_plane():
    # symmetric points at +-30 deg of azimuth about the x axis: along = atan(rms tan 30) = 30 deg, across 0;
    # the grid's elevation rows at +-10 deg give across = atan(tan 10 / cos 30) (the gnomonic plane)
    from boresight.estimate.align import point_spread_deg

    az, el = np.radians([-30.0, 30.0]), np.radians([-10.0, 10.0])
    A, E = np.meshgrid(az, el)
    g = np.stack([np.ones(4), np.tan(A).ravel(), np.tan(E).ravel() / np.cos(A).ravel()], -1)
    b = g / np.linalg.norm(g, axis=1, keepdims=True)          # gnomonic coordinates (tan az, tan el / cos az)
    along, across = point_spread_deg(b)
    assert along == pytest.approx(30.0, abs=1e-9)
    assert across == pytest.approx(np.degrees(np.arctan(np.tan(np.radians(10.0)) / np.cos(np.radians(30.0)))),
                                   abs=1e-9)
    # the same set about a direction 50 deg below the horizon (an oblique camera): the spread is the set's own
    R = Rotation.from_euler("y", 50, degrees=True).as_matrix()
    np.testing.assert_allclose(point_spread_deg(b @ R.T), (along, across), atol=1e-9)
    # shifted off the axis: the same spread about the points' own mean direction (a set of 3 at 20, 25, 40)
    one = np.radians(np.array([20.0, 25.0, 40.0]))
    c = np.stack([np.cos(one), np.sin(one), np.zeros(3)], -1)
    along, across = point_spread_deg(c)
    assert across == pytest.approx(0.0, abs=1e-9) and 5.0 < along < 15.0


def test_the_radians_hint_needs_every_heading_within_two_pi():
    from types import SimpleNamespace

    import pandas as pd

    from boresight.estimate.align import heading_radians_hint

    def hint(h):
        return heading_radians_hint(SimpleNamespace(ahrs=pd.DataFrame({"heading_deg": h}), ahrs_file="log/imu.csv"))
    assert "imu.csv heading_deg values all lie in 0.10 .. 6.28" in hint([0.1, 2 * np.pi])
    assert hint([0.1, 6.4]) is None and hint([7.0, 9.0]) is None          # degrees near north: no hint
    assert hint([]) is None
