"""Reference marks (issue 34, part 1): the body axes' attitude from marks (estimate.datum_fit) in closed form
and over numpy draws; the rejection of a mark on the wrong rivet; two marks take the rotation about their line
from the AHRS; [[marks]] read from session.toml; end to end (slow): a simulated session with four marks and
an AHRS mounted off the airframe's axes, each camera and the AHRS in the body axes within 3 sigma of the truth."""

import json
import shutil

import numpy as np
import pytest

from boresight.errors import InputError
from boresight.estimate.datum import fit_with_rejection
from boresight.estimate.datum_fit import MarkInputs, mark_fit
from boresight.formats.marks import parse_marks
from boresight.formats.toml import parse_toml
from boresight.geometry.attitude import M321, matrix_from_rotvec, rotvec_from_matrix

BODY = np.array([[6.2, 0.0, 0.55], [-6.8, 0.0, -0.35], [-0.6, -5.6, -0.25], [-0.6, 5.6, -0.25]])
M_TRUE = M321(*np.radians([123.4, 1.1, -0.6]))         # M_ned_datum
T_TRUE = np.array([2.0, -3.0, 0.5])


def _inputs(rng, sigma_ned=(0.003, 0.003, 0.006), body_sigma=0.001, body=BODY, offsets=None) -> MarkInputs:
    n = len(body)
    cov = np.broadcast_to(np.diag(np.asarray(sigma_ned, float) ** 2), (n, 3, 3)).copy()
    ned = T_TRUE + body @ M_TRUE.T
    if rng is not None:
        ned = ned + rng.standard_normal((n, 3)) * np.asarray(sigma_ned)
        body = body + body_sigma * rng.standard_normal((n, 3))
    if offsets is not None:
        ned = ned + offsets
    return MarkInputs(tuple(f"m{i}" for i in range(n)), ned, cov, np.asarray(body, float), np.full(n, body_sigma))


def test_exact_marks_give_the_rotation_and_no_residual():
    fit = mark_fit(_inputs(None))
    np.testing.assert_allclose(fit.M_ned_datum, M_TRUE, atol=1e-12)
    np.testing.assert_allclose(fit.t_ned_m, T_TRUE, atol=1e-9)
    np.testing.assert_allclose(fit.residual_m, 0.0, atol=1e-9)
    assert not fit.collinear


def test_covariance_equals_the_closed_form_for_isotropic_errors():
    """Equal isotropic errors s^2 = s_ned^2 + s_body^2: C_phi = s^2 (sum |q|^2 I - q q^T)^-1, q = M b about the
    centroid (the linearised Procrustes normal equations)."""
    s_ned, s_body = 0.004, 0.002
    inputs = _inputs(None, (s_ned,) * 3, s_body)
    q = (BODY - BODY.mean(0)) @ M_TRUE.T
    N = sum(qi @ qi * np.eye(3) - np.outer(qi, qi) for qi in q)
    expected = (s_ned ** 2 + s_body ** 2) * np.linalg.inv(N)
    np.testing.assert_allclose(mark_fit(inputs).covariance_rad2(inputs), expected, rtol=1e-4)


def test_covariance_covers_the_scatter_of_refits():
    """z^2 = phi^T C^-1 phi of 400 refits of independently drawn marks (anisotropic RTK): chi-square with 3 degrees
    of freedom, mean 3 (its standard error 0.12: the band is 3.5 of them)."""
    rng = np.random.default_rng(7)
    C = mark_fit(_inputs(None)).covariance_rad2(_inputs(None))
    z2 = []
    for _ in range(400):
        phi = rotvec_from_matrix(mark_fit(_inputs(rng)).M_ned_datum @ M_TRUE.T)
        z2.append(phi @ np.linalg.solve(C, phi))
    assert 2.6 < np.mean(z2) < 3.4
    assert 0.7 < np.mean(np.array(z2) < 3.3665) / 0.66 < 1.3     # P(chi2_3 < 3.3665) = 0.66


def test_mark_on_the_wrong_rivet_is_rejected_with_its_reason():
    offsets = np.zeros((4, 3))
    offsets[2] = [0.035, -0.02, 0.0]                     # 4 cm away: the neighbouring rivet
    inputs = _inputs(np.random.default_rng(3), offsets=offsets)
    fit, used, reasons, residual = fit_with_rejection(inputs, M_TRUE, 4.0)
    assert used.tolist() == [True, True, False, True]
    assert reasons[2].code == "mark_residual" and "wrong rivet" in str(reasons[2])
    assert 30 < 1000 * np.linalg.norm(residual[2]) < 50      # measured against the three good marks
    assert reasons[2].get("value_mm") == pytest.approx(1000 * np.linalg.norm(residual[2]))
    angle = np.degrees(np.linalg.norm(rotvec_from_matrix(fit.M_ned_datum @ M_TRUE.T)))
    assert angle < 0.2


def test_good_marks_are_kept():
    inputs = _inputs(np.random.default_rng(11))
    _, used, reasons, _ = fit_with_rejection(inputs, M_TRUE, 4.0)
    assert used.all() and not reasons


def test_two_marks_take_the_rotation_about_their_line_from_the_prior():
    """The prior is the truth turned 0.5 deg about the nose-tail line and 0.3 deg about an axis across it: the
    fit keeps the 0.5 deg about the line (the marks cannot see it; to second order, 0.003 deg) and removes the
    0.3 deg (they see it)."""
    body = BODY[:2]
    line_ned = M_TRUE @ (body[0] - body[1]) / np.linalg.norm(body[0] - body[1])
    across = np.cross(line_ned, [0, 0, 1.0])
    across /= np.linalg.norm(across)
    prior = matrix_from_rotvec(np.radians(0.3) * across) @ matrix_from_rotvec(
        np.radians(0.5) * line_ned) @ M_TRUE
    inputs = _inputs(None, body=body)
    fit = mark_fit(inputs, prior)
    assert fit.collinear
    phi = rotvec_from_matrix(fit.M_ned_datum @ M_TRUE.T)
    np.testing.assert_allclose(np.degrees(phi), 0.5 * line_ned, atol=4e-3)
    np.testing.assert_allclose(fit.J_prior, np.outer(line_ned, line_ned), atol=3e-3)   # only about the line
    with pytest.raises(ValueError):
        mark_fit(inputs)


def _toml(tmp_path, marks_text: str):
    (tmp_path / "gnss").mkdir(exist_ok=True)
    (tmp_path / "gnss" / "a.pos").write_text("")
    text = marks_text.encode()
    return parse_toml(tmp_path / "session.toml", text)


def test_no_marks_no_section():
    from types import SimpleNamespace

    from boresight.reports.datum_tables import datum_html
    assert datum_html(SimpleNamespace(datum=None)) == ""


def test_marks_tables_are_read_with_their_defaults(tmp_path):
    doc, T = _toml(tmp_path, '[[marks]]\nid = "nose"\nbody_m = [3.6, 0, 0.6]\nposition = "gnss/a.pos"\n'
                             'antenna_height_m = 0.12\n\n[[marks]]\nid = "tail"\nbody_m = [-6, 0, 0]\n'
                             'position = "gnss/a.pos"\nbody_sigma_m = 0.002\n')
    nose, tail = parse_marks(T, tmp_path, doc)
    assert (nose.id, nose.body_m, nose.antenna_height_m, nose.body_sigma_m) == ("nose", (3.6, 0.0, 0.6), 0.12, 0.001)
    assert (tail.antenna_height_m, tail.body_sigma_m, tail.line) == (0.0, 0.002, 7)
    assert parse_marks(T, tmp_path, {}) == ()


@pytest.mark.parametrize("text, field", [
    ('[[marks]]\nid = "a"\nbody_m = [1, 0, 0]\nposition = "gnss/a.pos"\n', "marks"),                  # one mark
    ('[[marks]]\nid = "a"\nbody_m = [1, 0, 0]\nposition = "gnss/a.pos"\n[[marks]]\nid = "a"\nbody_m = [2, 0, 0]\n'
     'position = "gnss/a.pos"\n', "marks[1].id"),                                                       # twice
    ('[[marks]]\nid = "a"\nbody_m = [1, 0, 0]\nposition = "gnss/b.pos"\n[[marks]]\nid = "b"\nbody_m = [2, 0, 0]\n'
     'position = "gnss/a.pos"\n', "marks[0].position"),                                                 # no file
    ('[[marks]]\nid = "a"\nbody_m = [1, 0]\nposition = "gnss/a.pos"\n[[marks]]\nid = "b"\nbody_m = [2, 0, 0]\n'
     'position = "gnss/a.pos"\n', "marks[0].body_m"),
    ('[[marks]]\nid = "a"\nbody_m = [1, 0, 0]\nposition = "gnss/a.pos"\nbody_sigma_m = 0\n[[marks]]\nid = "b"\n'
     'body_m = [2, 0, 0]\nposition = "gnss/a.pos"\n', "marks[0].body_sigma_m"),
    ('[[marks]]\nid = "a b"\nbody_m = [1, 0, 0]\nposition = "gnss/a.pos"\n[[marks]]\nid = "b"\nbody_m = [2, 0, 0]\n'
     'position = "gnss/a.pos"\n', "marks[0].id"),
])
def test_bad_marks_name_their_key(tmp_path, text, field):
    doc, T = _toml(tmp_path, text)
    with pytest.raises(InputError) as e:
        parse_marks(T, tmp_path, doc)
    assert e.value.field == field


# ------------------------------------------------------------------------------------- end to end (slow)

def _solve(folder, with_result=False):
    from boresight.estimate.pipeline import solve_session
    from boresight.estimate.serialise import result_dict
    sol = solve_session(folder)
    return (result_dict(sol), sol) if with_result else result_dict(sol)


def _angles(d):
    return np.array([d["yaw_deg"], d["pitch_deg"], d["roll_deg"]])


def _z2(d, truth_ypr):
    e = _angles(d) - np.asarray(truth_ypr)
    return float(e @ np.linalg.solve(np.asarray(d["covariance_deg2"]), e))


@pytest.fixture(scope="module")
def marked(simulated):
    from boresight.simulate.marks import MARKS_OVERRIDES
    return simulated(preset="paper", seed=5, grid=(4, 3), camera_ids=("pan", "colour"), **MARKS_OVERRIDES)


@pytest.mark.slow
def test_cameras_and_ahrs_in_the_body_axes(marked):
    from boresight.reports.datum_tables import datum_html
    folder, truth = marked
    r, sol = _solve(folder, with_result=True)
    html = datum_html(sol)                              # the report's "Aircraft axes" section
    assert "Aircraft axes" in html and html.count("data-frame=") == 1 + len(r["cameras"])
    assert r["datum"]["roll_from"] == "marks" and all(m["used"] for m in r["datum"]["marks"])
    for c in r["cameras"]:
        d = c["datum"]
        t = truth["datum"]["cameras"][c["id"]]
        np.testing.assert_allclose(d["M_cam_datum"], M321(*np.radians(_angles(d))), atol=1e-12)
        assert np.all(np.abs(_angles(d) - t["ypr_deg"]) < 3 * np.array(list(d["sigma_deg"].values())))
        assert d["sigma_deg"]["yaw"] <= 0.4 * c["sigma_deg"]["yaw"]
    a = r["datum"]["ahrs"]
    sigma = np.array(list(a["sigma_deg"].values()))
    assert np.all(np.abs(_angles(a) - truth["datum"]["ahrs_as_read"]["ypr_deg"]) < 3 * sigma)
    # z^2 of this session's estimates (each camera and the AHRS, 3 dof each; they share the marks' errors)
    z2 = [_z2(c["datum"], truth["datum"]["cameras"][c["id"]]["ypr_deg"]) for c in r["cameras"]]
    assert np.mean(z2 + [_z2(a, truth["datum"]["ahrs_as_read"]["ypr_deg"])]) < 3 * 3


@pytest.mark.slow
def test_wrong_rivet_and_two_marks_end_to_end(marked, tmp_path):
    folder = tmp_path / "s"
    shutil.copytree(marked[0], folder)
    toml = (folder / "session.toml").read_text()
    moved = toml.replace("-0.6,\n    5.6,", "-0.56,\n    5.6,")        # right-wing mark 4 cm off in body_m
    assert moved != toml
    (folder / "session.toml").write_text(moved)
    r = _solve(folder)
    rows = {m["id"]: m for m in r["datum"]["marks"]}
    assert not rows["right-wing"]["used"] and "wrong rivet" in rows["right-wing"]["reason"]
    assert all(rows[k]["used"] for k in ("nose", "tail", "left-wing"))
    assert any("right-wing rejected" in w for w in r["datum"]["warnings"])
    two = toml[:toml.index('[[marks]]\nid = "left-wing"')]                 # nose and tail only
    (folder / "session.toml").write_text(two)
    r = _solve(folder)
    assert r["datum"]["roll_from"] == "ahrs" and any("roll_from" in w for w in r["datum"]["warnings"])
    assert len(r["datum"]["marks"]) == 2 and json.dumps(r, allow_nan=False)


# ------------------------------------------------------------------------------------------ export --frame datum

def _datum_result():
    """A result with one camera and a datum: the AHRS yawed 0.5 deg right of the nose in the body axes, the camera
    looking forward in the body axes (M_cam_datum = I) and so yawed 0.5 deg left in the AHRS's."""
    M_ahrs = M321(np.radians(0.5), 0.0, 0.0)
    cam = {"id": "fwd", "M_cam_body": M_ahrs.T.tolist(), "covariance_deg2": np.eye(3).tolist(),
           "datum": {"M_cam_datum": np.eye(3).tolist(), "covariance_deg2": (0.01 * np.eye(3)).tolist()}}
    return {"cameras": [cam], "datum": {"ahrs": {"M_ahrs_datum": M_ahrs.tolist()}}}


def test_export_in_the_body_axes(tmp_path):
    import yaml

    from boresight.formats.exports import export
    export(_datum_result(), "ros-tf", tmp_path, frame="datum")
    entries = {e["child"]: e for e in yaml.safe_load((tmp_path / "static_transforms.yaml").read_text())}
    q = entries["imu_link"]["rotation"]
    # a yaw of 0.5 deg to the right (FRD) is -0.5 deg about FLU's z (up): q = (0, 0, sin(-0.25 deg), cos(0.25 deg))
    np.testing.assert_allclose([q["x"], q["y"], q["z"], q["w"]],
                               [0, 0, -np.sin(np.radians(0.25)), np.cos(np.radians(0.25))], atol=1e-12)
    # the camera looks along the body axes' nose: its optical z (forward) is base_link's x (forward)
    q = entries["fwd_optical"]["rotation"]
    x, y, z, w = q["x"], q["y"], q["z"], q["w"]
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    np.testing.assert_allclose(R @ [0, 0, 1], [1, 0, 0], atol=1e-12)
    export(_datum_result(), "urdf", tmp_path / "u", frame="datum")
    assert 'child link="imu_link"' in (tmp_path / "u" / "boresight.urdf").read_text()
    export(_datum_result(), "urdf", tmp_path / "b")           # the AHRS's axes: no imu_link
    assert "imu_link" not in (tmp_path / "b" / "boresight.urdf").read_text()


def test_export_in_the_body_axes_needs_marks(tmp_path):
    from boresight.formats.exports import export
    r = _datum_result()
    del r["datum"]
    with pytest.raises(InputError) as e:
        export(r, "urdf", tmp_path, frame="datum")
    assert e.value.field == "--frame" and "[[marks]]" in str(e.value)


def test_simulate_marks_is_not_written_live(tmp_path, capsys):
    from boresight.cli import main
    assert main(["simulate", str(tmp_path / "x"), "--marks", "--live"]) == 2
    assert "--marks" in capsys.readouterr().err and not (tmp_path / "x").exists()


def test_simulated_marks_lie_where_the_mounting_puts_them():
    """truth.json's marks against the configuration: each mark's ECEF position minus the AHRS origin, in NED at the
    site, is M_ned_datum @ body_m_true, M_ned_datum = (M321(mount)^T M321(attitude))^T; the stated body_m within
    5 body sigmas of the true one."""
    from boresight.geometry.geodesy import M_ned_ecef
    from boresight.simulate import draw_session, make_config
    from boresight.simulate.marks import MARKS_OVERRIDES, SIM_MARKS
    cfg = make_config("paper", grid=(2, 2), camera_ids=("pan",), **MARKS_OVERRIDES)
    sim = draw_session(cfg, seed=4)
    t = sim.truth["datum"]
    M_nd = (M321(*np.radians(cfg.ahrs_mount_deg)).T @ M321(*np.radians([cfg.heading_deg, cfg.pitch_deg,
                                                                         cfg.roll_deg]))).T
    R = M_ned_ecef(np.radians(cfg.lat_deg), np.radians(cfg.lon_deg))
    origin = np.array(sim.truth["ahrs_origin_ecef_m"])
    for mid, m in t["marks"].items():
        np.testing.assert_allclose(R @ (np.array(m["mark_ecef_m"]) - origin), M_nd @ m["body_m_true"], atol=1e-6)
        assert np.all(np.abs(np.subtract(m["body_m_true"], SIM_MARKS[mid])) < 5 * cfg.mark_body_sigma_m)
    assert [e["id"] for e in sim.session_toml["marks"]] == list(SIM_MARKS)
    assert sim.truth["ahrs_bias_deg"]["heading"] == 0.3
    assert set(sim.surveys) == {"pan"} | {f"mark-{k}" for k in SIM_MARKS}


def test_one_mark_with_a_fix_gives_no_body_axes(tmp_path):
    from types import SimpleNamespace

    import pandas as pd

    from boresight.estimate.datum import solve_datum
    from boresight.formats.marks import MarkSpec

    def survey(q):
        epochs = pd.DataFrame({"Q": [q] * 3, "x_m": [4.5e6] * 3, "y_m": [1.1e6] * 3, "z_m": [4.3e6] * 3})
        return SimpleNamespace(epochs=epochs, cov_ecef_m2=np.broadcast_to(np.eye(3) * 1e-5, (3, 3, 3)), path="a.pos")

    marks = (MarkSpec("nose", (5.0, 0, 0), tmp_path / "a.pos"), MarkSpec("tail", (-5.0, 0, 0), tmp_path / "b.pos"))
    session = SimpleNamespace(marks=marks, mark_positions={"nose": survey(2), "tail": survey(1)})
    d = solve_datum(session, None, [], 4.0)
    assert d.ahrs is None and d.cameras == {} and d.roll_from is None
    assert [(m.id, m.used, m.reason.code) for m in d.marks] == [("nose", False, "mark_no_fix"),
                                                                 ("tail", False, "mark_alone")]
    assert "need two or more" in d.warnings[0]
