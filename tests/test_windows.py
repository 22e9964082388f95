"""Acquisition windows and their gates (``boresight.estimate.windows``) on hand-made logs whose averages,
scatter and trends are known in closed form: a heading that crosses 0/360, a pitch ramp of known slope, a
roll that alternates +-a, RTK epochs of known sd with float ones among them, a target that moves, and
the inclusive window bounds. The session is test_session's tiny one (AHRS at 10 Hz, RTK at 1 Hz, windows of
10 s starting at 5, 25 and 45 s, magnetic heading with a declination of 2.5 deg)."""

import shutil

import numpy as np
import pandas as pd
import pytest
from test_session import T0, make_session, utc

from boresight.errors import InputError
from boresight.estimate.reasons import has
from boresight.estimate.windows import ACQUISITION_COLUMNS, acquisition_table, camera_position, mean_attitude_rad
from boresight.formats.rtklib import write_pos
from boresight.formats.session import load_session
from boresight.geometry.geodesy import M_ned_ecef, ecef_to_geodetic

DECLINATION_DEG = 2.5
TARGET = np.array([1113194.9, -4842853.7, 3985333.0])
T_AHRS = T0 + np.arange(0, 600) * np.timedelta64(100, "ms")     # GPST, 10 Hz for 60 s
T_RTK = T0 + np.arange(61) * np.timedelta64(1, "s")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return make_session(tmp_path_factory.mktemp("w") / "tiny")


@pytest.fixture
def root(tmp_path, tiny):
    return shutil.copytree(tiny, tmp_path / "tiny")


def write_ahrs(root, heading, pitch, roll):
    pd.DataFrame({"time": utc(T_AHRS), "heading_deg": heading, "pitch_deg": pitch, "roll_deg": roll}).to_csv(
        root / "ahrs.csv", index=False)


def write_target(root, xyz=None, Q=1, sd_m=(0.01, 0.01, 0.01)):
    xyz = np.tile(TARGET, (len(T_RTK), 1)) if xyz is None else xyz
    write_pos(root / "gnss" / "target.pos", T_RTK, xyz, Q, 12, np.diag(np.square(sd_m)), layout="xyz")


def set_quality(root, text):
    toml = (root / "session.toml").read_text().replace("[quality]\n", "[quality]\n" + text + "\n")
    (root / "session.toml").write_text(toml)


def table(root):
    return acquisition_table(load_session(root)).set_index("id")


def test_windows_are_inclusive_and_their_means_are_the_samples_means(root):
    t_s = np.arange(600) / 10.0
    write_ahrs(root, 123.4, 1.5 + 0.001 * t_s, -0.7)
    acq = table(root)
    # [5 s, 15 s] at 10 Hz holds samples 50 .. 150: 101 samples, and the RTK epochs 5 .. 15: 11
    assert (acq["n_ahrs"] == 101).all() and (acq["n_epochs"] == 11).all() and (acq["n_fixed"] == 11).all()
    for a, start in zip(("p1", "p2", "p3"), (5, 25, 45)):
        assert acq.loc[a, "pitch_deg"] == pytest.approx(1.5 + 0.001 * (start + 5), abs=1e-12)
    assert acq["heading_true_deg"].to_numpy() == pytest.approx(123.4 + DECLINATION_DEG, abs=1e-9)
    assert acq["used"].all() and all(r is None for r in acq["reason"])      # None, not NaN, in result.json


def test_heading_is_averaged_on_the_circle_and_declination_added(root):
    # 359.9 and 0.1 deg alternate: their circular mean is 0 (an arithmetic mean would say 180)
    heading = np.where(np.arange(600) % 2 == 0, 359.9, 0.1)
    write_ahrs(root, heading, 0.0, 0.0)
    acq = table(root)
    # each window holds 51 samples of -0.1 and 50 of +0.1 deg: mean -0.1 / 101 deg (to ~1e-11 deg on the circle)
    n, a = 101, 0.1
    assert acq["heading_true_deg"].to_numpy() == pytest.approx(DECLINATION_DEG - a / n, abs=1e-8)
    # the spread about that mean: +-0.1 deg, not 180 deg; sample std of 101 values alternating +-a
    mean = a * (1 if n % 2 else 0) / n
    expected = np.sqrt(((n + 1) // 2 * (a - mean) ** 2 + n // 2 * (a + mean) ** 2) / (n - 1))
    assert acq["heading_std_deg"].to_numpy() == pytest.approx(expected, rel=1e-9)
    att = mean_attitude_rad(acq.reset_index())
    assert np.degrees(att[0]) == pytest.approx(DECLINATION_DEG - a / n, abs=1e-8)


def test_true_heading_takes_no_declination(root):
    toml = (root / "session.toml").read_text().replace('heading_reference = "magnetic"\ndeclination_deg = 2.5',
                                                        'heading_reference = "true"')
    (root / "session.toml").write_text(toml)
    write_ahrs(root, 359.95, 0.0, 0.0)
    assert table(root)["heading_true_deg"].to_numpy() == pytest.approx(359.95, abs=1e-9)


def test_a_drifting_or_noisy_window_is_rejected_with_the_angle_and_its_value(root):
    # pitch ramps at 0.01 deg/s in the first window only: drift = 0.01 x 10 s = 0.1 deg over the window;
    # roll alternates +-0.08 deg in the last one: std ~0.0804 deg (above 0.05); p2 stays clean
    t_s = np.arange(600) / 10.0
    pitch = np.where(t_s < 20, 0.01 * t_s, 0.0)
    roll = np.where(t_s > 40, np.where(np.arange(600) % 2 == 0, 0.08, -0.08), 0.0)
    write_ahrs(root, 90.0, pitch, roll)
    acq = table(root)
    assert acq.loc["p1", "pitch_drift_deg"] == pytest.approx(0.1, rel=1e-9)
    assert acq.loc["p2", "pitch_drift_deg"] == pytest.approx(0.0, abs=1e-12)
    assert has(acq.loc["p1", "reasons"], "ahrs_drift", angle="pitch")
    drift = next(r for r in acq.loc["p1", "reasons"] if r.code == "ahrs_drift")
    assert drift.get("value") == pytest.approx(0.1, rel=1e-9) and drift.get("limit") == 0.05
    std = next(r for r in acq.loc["p3", "reasons"] if r.code == "ahrs_std")
    assert std.get("value") == pytest.approx(acq.loc["p3", "roll_std_deg"]) and std.get("limit") == 0.05
    assert not has(acq.loc["p1", "reasons"], "ahrs_std", angle="pitch")   # std of the ramp 0.029 < 0.05
    assert acq.loc["p1", "pitch_std_deg"] == pytest.approx(0.01 * np.std(np.arange(101) / 10, ddof=1), rel=1e-9)
    assert has(acq.loc["p3", "reasons"], "ahrs_std", angle="roll")
    assert acq.loc["p3", "roll_drift_deg"] < 0.01
    assert list(acq["used"]) == [False, True, False]
    assert "pitch" in acq.loc["p1", "reason"] and "roll" in acq.loc["p3", "reason"]


def test_gates_are_strict_inequalities_at_the_stated_limits(root):
    t_s = np.arange(600) / 10.0
    write_ahrs(root, 90.0, np.where(t_s < 20, 0.01 * t_s, 0.0), 0.0)
    set_quality(root, "ahrs_max_drift_deg = [0.2, 0.1000001, 0.05]\nmin_ahrs_samples = 101\nmin_fixed_epochs = 11")
    acq = table(root)
    assert acq["used"].all()                       # drift 0.1 < 0.1000001, 101 samples, 11 fixed epochs
    toml = root / "session.toml"
    toml.write_text(toml.read_text().replace("min_ahrs_samples = 101", "min_ahrs_samples = 102"))
    assert not table(root)["used"].any()
    assert has(table(root).loc["p1", "reasons"], "ahrs_samples", n=101, limit=102)


def test_rtk_covariance_is_the_error_of_the_mean_and_float_epochs_are_left_out(root):
    # sd 1/2/3 cm per ECEF axis: the window's covariance is the epochs' (RTK errors are time-correlated), not
    # divided by their number; epochs 10 .. 12 float (Q = 2): 8 fixed in p1's window, the mean theirs
    Q = np.ones(len(T_RTK), int)
    Q[10:13] = 2
    xyz = np.tile(TARGET, (len(T_RTK), 1))
    xyz[10:13] += [5.0, 0.0, 0.0]                          # the float epochs are off: they must not count
    write_target(root, xyz, Q, sd_m=(0.01, 0.02, 0.03))
    acq = table(root)
    assert acq.loc["p1", "n_fixed"] == 8 and acq.loc["p1", "n_epochs"] == 11 and acq.loc["p2", "n_fixed"] == 11
    np.testing.assert_allclose(np.stack(acq["target_cov_ecef_m2"]),
                               np.broadcast_to(np.diag([1e-4, 4e-4, 9e-4]), (3, 3, 3)), rtol=1e-3, atol=1e-12)
    assert acq["target_sd_max_m"].to_numpy() == pytest.approx(0.03, rel=1e-3)
    np.testing.assert_allclose(acq.loc["p1", ["target_x_m", "target_y_m", "target_z_m"]].to_numpy(float), TARGET,
                               rtol=0, atol=1e-3)
    assert acq["target_spread_m"].to_numpy() == pytest.approx(0.0, abs=1e-3)
    assert acq["used"].all()


def test_a_window_without_enough_fixed_epochs_or_too_large_an_sd_is_rejected(root):
    Q = np.ones(len(T_RTK), int)
    Q[25:36] = 2                                           # p2's window: no fixed epoch
    Q[45:52] = 2                                           # p3's: 4 fixed (< min_fixed_epochs = 5)
    write_target(root, Q=Q, sd_m=(0.01, 0.01, 0.06))        # 6 cm > max_rtk_sd_m = 5 cm everywhere
    acq = table(root)
    assert acq.loc["p2", "reasons"][0].code == "no_fixed_epoch" and np.isnan(acq.loc["p2", "target_x_m"])
    assert has(acq.loc["p3", "reasons"], "fixed_epochs", n=4, limit=5)
    rtk = next(r for r in acq.loc["p1", "reasons"] if r.code == "rtk_sd")
    assert rtk.get("value_cm") == pytest.approx(6.0, rel=1e-3) and rtk.get("limit_cm") == pytest.approx(5.0)
    assert not acq["used"].any()


def test_a_target_that_moves_in_its_window_is_rejected(root):
    # the target carried 20 cm east then back within p2's window: the scatter of its fixed positions along
    # their widest axis, rms = the sample sd of the displacement along that axis
    xyz = np.tile(TARGET, (len(T_RTK), 1))
    lat, lon, _ = ecef_to_geodetic(TARGET)
    east = M_ned_ecef(float(lat), float(lon))[1]
    step = np.zeros(len(T_RTK))
    step[28:33] = 0.2
    xyz += step[:, None] * east
    write_target(root, xyz)
    acq = table(root)
    assert acq.loc["p2", "target_spread_m"] == pytest.approx(np.std(step[25:36], ddof=1), rel=1e-3)
    moved = next(r for r in acq.loc["p2", "reasons"] if r.code == "target_moved")
    assert moved.get("value_cm") == pytest.approx(100 * np.std(step[25:36], ddof=1), rel=1e-3)
    assert moved.get("limit_cm") == pytest.approx(5.0)
    assert acq.loc["p1", "used"] and acq.loc["p3", "used"] and not acq.loc["p2", "used"]


def test_the_phase_centre_offset_lowers_the_target_along_the_local_up(root):
    toml = (root / "session.toml").read_text().replace('[target]\n', '[target]\nphase_centre_offset_m = 0.05\n')
    (root / "session.toml").write_text(toml)
    acq = table(root)
    lat, lon, _ = ecef_to_geodetic(TARGET)
    down = M_ned_ecef(float(lat), float(lon))[2]
    np.testing.assert_allclose(acq.loc["p1", ["target_x_m", "target_y_m", "target_z_m"]].to_numpy(float),
                               TARGET + 0.05 * down, rtol=0, atol=1e-4)


def test_camera_position_is_its_fixed_mean_plus_the_offset_in_the_parked_attitude(root):
    toml = root / "session.toml"
    toml.write_text(toml.read_text().replace('id = "vis"\n', 'id = "vis"\nantenna_offset_body_m = [0.1, -0.2, 0.3]\n'))
    session = load_session(root)
    xyz0, cov = camera_position(session, "vis")                              # no attitude: the survey
    np.testing.assert_allclose(xyz0, [1113150.0, -4842800.0, 3985300.0], rtol=0, atol=1e-3)   # ECEF: no rtol
    np.testing.assert_allclose(cov, np.eye(3) * 1e-4, rtol=1e-3)
    M = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])      # body x -> ECEF y, body y -> -x
    xyz, _ = camera_position(session, "vis", M)
    np.testing.assert_allclose(xyz - xyz0, [0.2, 0.1, 0.3], rtol=0, atol=1e-9)
    ir, _ = camera_position(session, "ir", M)                                 # no offset stated
    np.testing.assert_allclose(ir, [1113151.0, -4842800.0, 3985300.0], rtol=0, atol=1e-3)


def test_every_column_is_filled_from_its_window(root):
    write_ahrs(root, 123.4, 1.5, -0.7)
    acq = table(root).reset_index()
    assert list(acq.columns) == list(ACQUISITION_COLUMNS)
    for col in ACQUISITION_COLUMNS:
        if col != "reason":
            assert acq[col].notna().all(), col
    starts = T0 + np.array([5, 25, 45]) * np.timedelta64(1, "s")            # GPST (the CSV is in UTC)
    assert list(acq["start"]) == list(starts) and list(acq["end"]) == list(starts + np.timedelta64(10, "s"))
    assert acq["pitch_deg"].to_numpy() == pytest.approx(1.5) and acq["roll_deg"].to_numpy() == pytest.approx(-0.7)
    for angle in ("heading", "pitch", "roll"):
        assert acq[f"{angle}_std_deg"].to_numpy() == pytest.approx(0, abs=1e-9)
        assert acq[f"{angle}_drift_deg"].to_numpy() == pytest.approx(0, abs=1e-9)
    # tiny's target.pos is RTKLIB's llh layout with sd 1 cm per axis: the file's own (sdn, sde, sdu)
    np.testing.assert_allclose(np.stack(acq["target_sd_file_m"]), 0.01, rtol=1e-3)


def test_the_file_sd_is_reported_in_the_files_own_axes(root):
    write_target(root, sd_m=(0.01, 0.02, 0.03))                  # xyz layout: sdx, sdy, sdz
    np.testing.assert_allclose(table(root).loc["p1", "target_sd_file_m"], (0.01, 0.02, 0.03), rtol=1e-3)
    lat, lon, _ = ecef_to_geodetic(TARGET)
    R = M_ned_ecef(float(lat), float(lon)).T                     # NED -> ECEF
    enu_to_ned = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
    cov = R @ enu_to_ned @ np.diag([0.02, 0.01, 0.04]) ** 2 @ enu_to_ned.T @ R.T   # sd east 2, north 1, up 4 cm
    write_pos(root / "gnss" / "target.pos", T_RTK, np.tile(TARGET, (len(T_RTK), 1)), 1, 12, cov)   # llh layout
    np.testing.assert_allclose(table(root).loc["p1", "target_sd_file_m"], (0.01, 0.02, 0.04), rtol=1e-3)


def test_target_sigma_m_replaces_the_files_covariance_but_not_its_gate(root):
    write_target(root, sd_m=(0.01, 0.02, 0.03))
    toml = root / "session.toml"
    toml.write_text(toml.read_text().replace("[errors]\n", "[errors]\ntarget_sigma_m = 0.004\n"))
    acq = table(root)
    np.testing.assert_allclose(acq.loc["p1", "target_cov_ecef_m2"], np.eye(3) * 0.004 ** 2, rtol=1e-12)
    assert acq.loc["p1", "target_sd_max_m"] == pytest.approx(0.03, rel=1e-3)     # the file's, for the gate


def test_sparse_windows_have_the_documented_std_and_drift(root):
    # p1 keeps 2 AHRS samples (t = 5, 10 s), p2 one (t = 30 s), p3 three (t = 45, 50, 55 s) of a pitch ramp
    # 0.01 deg/s and a heading ramp 0.03 deg/s about 90 deg: drift needs 3 samples (the fitted slope x 10 s),
    # the std 2 (one sample: 0)
    keep = (T_AHRS < T0 + np.timedelta64(5, "s")) | (T_AHRS > T0 + np.timedelta64(55, "s"))
    for t in (5, 10, 30, 45, 50, 55):
        keep |= T_AHRS == T0 + np.timedelta64(t, "s")
    keep &= ~((T_AHRS > T0 + np.timedelta64(15, "s")) & (T_AHRS < T0 + np.timedelta64(25, "s")))
    t_s = (T_AHRS - T0) / np.timedelta64(1, "s")
    pd.DataFrame({"time": utc(T_AHRS[keep]), "heading_deg": 90.0 + 0.03 * t_s[keep], "pitch_deg": 0.01 * t_s[keep],
                  "roll_deg": 0.0}).to_csv(root / "ahrs.csv", index=False)
    set_quality(root, "min_ahrs_samples = 1")
    acq = table(root)
    assert list(acq["n_ahrs"]) == [2, 1, 3]
    assert acq.loc["p1", "pitch_drift_deg"] == 0.0 and acq.loc["p1", "heading_drift_deg"] == 0.0
    assert acq.loc["p1", "pitch_std_deg"] == pytest.approx(np.std([0.05, 0.10], ddof=1), rel=1e-9)
    assert acq.loc["p2", "pitch_std_deg"] == 0.0 and acq.loc["p2", "pitch_drift_deg"] == 0.0
    assert acq.loc["p3", "pitch_drift_deg"] == pytest.approx(0.1, rel=1e-9)
    assert acq.loc["p3", "heading_drift_deg"] == pytest.approx(0.3, rel=1e-9)
    assert acq.loc["p3", "heading_true_deg"] == pytest.approx(90.0 + 0.03 * 50 + DECLINATION_DEG, abs=1e-9)
    assert has(acq.loc["p3", "reasons"], "ahrs_drift", angle="heading")
    assert list(acq["used"]) == [True, True, False]


def test_the_most_basic_reason_comes_first(root):
    # p1: too few AHRS samples and a noisy roll; p2: a pitch drift and no fixed epoch -- the missing data
    # (samples, fix) heads the list, before the gates it makes moot
    t_s = (T_AHRS - T0) / np.timedelta64(1, "s")
    keep = ~((t_s > 5.0) & (t_s < 15.0) & (np.arange(600) % 15 != 0))          # p1: 8 samples
    roll = 0.5 * (-1.0) ** (np.arange(600) // 15)                             # alternating between them
    pitch = np.where((t_s > 20) & (t_s < 40), 0.02 * t_s, 0.0)
    pd.DataFrame({"time": utc(T_AHRS[keep]), "heading_deg": 90.0, "pitch_deg": pitch[keep],
                  "roll_deg": np.where(t_s[keep] < 20, roll[keep], 0.0)}).to_csv(root / "ahrs.csv", index=False)
    Q = np.ones(len(T_RTK), int)
    Q[25:36] = 2
    write_target(root, Q=Q)
    acq = table(root)
    assert acq.loc["p1", "reasons"][0].code == "ahrs_samples" and has(acq.loc["p1", "reasons"], "ahrs_std")
    assert acq.loc["p2", "reasons"][0].code == "no_fixed_epoch" and has(acq.loc["p2", "reasons"], "ahrs_drift")
    assert np.stack(acq.loc["p2", "target_cov_ecef_m2"]).shape == (3, 3)
    assert np.isnan(acq.loc["p2", "target_cov_ecef_m2"]).all() and len(acq.loc["p2", "target_sd_file_m"]) == 3
    assert acq.loc["p2", "reason"].startswith("no fixed")


def test_one_fixed_epoch_has_no_spread(root):
    Q = np.full(len(T_RTK), 2)
    Q[10] = 1
    Q[25:36] = 1
    Q[45:56] = 1
    write_target(root, Q=Q)
    acq = table(root)
    assert acq.loc["p1", "n_fixed"] == 1 and acq.loc["p1", "target_spread_m"] == 0.0
    assert has(acq.loc["p1", "reasons"], "fixed_epochs", n=1, limit=5)


@pytest.mark.parametrize("what", ["ahrs", "rtk"])
def test_a_window_with_no_sample_is_an_error_naming_its_line(root, what):
    t_s = (T_AHRS - T0) / np.timedelta64(1, "s")
    if what == "ahrs":
        keep = ~((t_s >= 24.0) & (t_s <= 36.0))
        pd.DataFrame({"time": utc(T_AHRS[keep]), "heading_deg": 1.0, "pitch_deg": 0.0, "roll_deg": 0.0}).to_csv(
            root / "ahrs.csv", index=False)
    else:
        keep = ~((T_RTK >= T0 + np.timedelta64(24, "s")) & (T_RTK <= T0 + np.timedelta64(36, "s")))
        write_pos(root / "gnss" / "target.pos", T_RTK[keep], np.tile(TARGET, (keep.sum(), 1)), 1, 12,
                  np.eye(3) * 1e-4, layout="xyz")
    # (the RTK case is caught by the session loader already, with its own words)
    with pytest.raises(InputError, match=("no AHRS sample" if what == "ahrs" else "no target RTK epoch")
                       + r" in window .*the files or time scales do not match") as e:
        table(root)
    assert "acquisitions.csv" in str(e.value) and ":3:" in str(e.value)          # p2 is on line 3


def test_a_heading_near_90_deg_is_unwrapped_about_its_own_mean(root):
    # 89.9 and 90.1 alternate: a std of ~0.1 deg (deviations taken about the circular mean, wrapped)
    write_ahrs(root, np.where(np.arange(600) % 2 == 0, 89.9, 90.1), 0.0, 0.0)
    acq = table(root)
    assert acq["heading_std_deg"].to_numpy() == pytest.approx(0.1, rel=0.01)
    assert acq["heading_true_deg"].to_numpy() == pytest.approx(90.0 - 0.1 / 101 + DECLINATION_DEG, abs=1e-8)


def test_two_fixed_epochs_apart_have_the_spread_of_two_points(root):
    # two fixed epochs d apart: the sample covariance along their line is d^2 / 2, the spread d / sqrt 2
    Q = np.full(len(T_RTK), 2)
    Q[[7, 8]] = 1
    Q[25:36] = 1
    Q[45:56] = 1
    xyz = np.tile(TARGET, (len(T_RTK), 1))
    xyz[8] += [0.06, 0.0, 0.08]                                   # 10 cm from epoch 7
    write_target(root, xyz, Q)
    assert table(root).loc["p1", "target_spread_m"] == pytest.approx(0.1 / np.sqrt(2), rel=1e-6)


def test_camera_sigma_m_replaces_the_survey_covariance(root):
    toml = root / "session.toml"
    toml.write_text(toml.read_text().replace("[errors]\n", "[errors]\ncamera_sigma_m = 0.004\n"))
    _, cov = camera_position(load_session(root), "vis")
    np.testing.assert_allclose(cov, np.eye(3) * 0.004 ** 2, rtol=1e-12)


def test_a_camera_survey_without_a_fixed_epoch_is_refused(root):
    from boresight.errors import SolveError

    te = T0 + np.arange(10) * np.timedelta64(1, "s")
    write_pos(root / "gnss" / "vis.pos", te, np.tile([1113150.0, -4842800.0, 3985300.0], (10, 1)), 2, 12,
              np.eye(3) * 1e-4, layout="xyz", time_format="week", time_scale="UTC")
    with pytest.raises(SolveError, match="vis.*fix") as e:
        camera_position(load_session(root), "vis")
    assert getattr(e.value, "code", None) == "no_survey_fix"
