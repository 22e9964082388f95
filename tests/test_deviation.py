"""The AHRS's deviation card from sessions with reference marks on several headings (issue 34, part 2): result.json
dicts built here from a known card, an AHRS mounting and the airframe's attitude on eight headings 45 deg apart,
the AHRS as it read perturbed by N(0, 0.05^2) deg about its down axis (the marks' and the declination's error)."""

import numpy as np
import pytest
from _observations import write_noisy_pixels

from boresight.estimate.deviation import card_lines, heading_deviation
from boresight.geometry.attitude import M321, euler321_from_matrix, matrix_from_rotvec

CARD = np.array([0.10, 0.30, -0.20, 0.12, -0.08])   # A..E (deg) of the AHRS's own heading error
MOUNT_DEG = (0.4, -0.25, 0.2)                          # the AHRS on the airframe: its yaw adds to A
DECL_DEG = 3.0
SIGMA_DEG = 0.05


def _card(h_deg):
    h = np.radians(h_deg)
    return CARD @ [1, np.sin(h), np.cos(h), np.sin(2 * h), np.cos(2 * h)]


def _result(H_deg, rng, pitch=0.8, roll=-0.4):
    M_datum_ned = M321(*np.radians([H_deg, pitch, roll]))
    h_a, p_a, r_a = np.degrees(euler321_from_matrix(M321(*np.radians(MOUNT_DEG)) @ M_datum_ned))
    h_read = h_a
    for _ in range(20):                                  # the card is a function of the heading it reads
        h_read = h_a + _card(h_read - DECL_DEG)
    M_read = M321(*np.radians([h_read, p_a, r_a]))
    noise = matrix_from_rotvec(np.radians(SIGMA_DEG * rng.standard_normal()) * M_read[:, 2])
    M_ahrs_datum = noise @ M_read @ M_datum_ned.T
    return {"declination": {"deg": DECL_DEG},
            "acquisitions": [{"used": True, "heading_deg": float(np.mod(h_read, 360)), "pitch_deg": p_a,
                              "roll_deg": r_a}],
            "datum": {"ahrs": {"M_ahrs_datum": M_ahrs_datum.tolist(), "sigma_deg": {"yaw": SIGMA_DEG}}}}


def _truth():
    # delta = heading read - the airframe's true heading = the mounting's yaw (to first order) + the card
    return CARD + [MOUNT_DEG[0], 0, 0, 0, 0]


def test_eight_headings_give_the_card_within_3_sigma_and_0_06_deg():
    rng = np.random.default_rng(1)
    results = [_result(H, rng) for H in np.arange(0.0, 360.0, 45.0)]
    dev = heading_deviation(results, [f"s{k}" for k in range(8)])
    coef = np.array([dev["coefficients_deg"][k] for k in "ABCDE"])
    sig = np.array([dev["sigma_deg"][k] for k in "ABCDE"])
    assert np.all(np.abs(coef - _truth()) < 3 * sig + 0.002)   # + the first-order terms of pitch and roll
    assert np.all(sig[1:] <= 0.06)
    # sigma of B..E for 8 equally spaced headings: sigma sqrt(2 / 8); of A: sigma / sqrt(8) (the headings read: the
    # card moves them by tenths of a degree, hence 1 %)
    np.testing.assert_allclose(sig, SIGMA_DEG * np.sqrt([1 / 8, 2 / 8, 2 / 8, 2 / 8, 2 / 8]), rtol=0.01)
    card = {e["heading_deg"]: e for e in dev["card"]}
    assert len(card) == 12 and card[90.0]["correction_deg"] == pytest.approx(
        -(coef @ [1, 1, 0, 0, -1]), abs=1e-12)                   # h = 90: sin 1, cos 0, sin 2h 0, cos 2h -1
    lines = card_lines(dev)
    assert "add (deg)" in lines[3] and len(lines[2].split()) == 2 + 12


def test_coefficients_cover_their_errors_over_seeds():
    """z^2 of the five coefficients over 40 seeds: chi-square(5), mean 5 (sd of the mean 0.5) at level attitude."""
    z2 = []
    for seed in range(40):
        rng = np.random.default_rng(100 + seed)
        dev = heading_deviation([_result(H, rng, 0.0, 0.0) for H in np.arange(10.0, 360.0, 45.0)], list("abcdefgh"))
        e = np.array([dev["coefficients_deg"][k] for k in "ABCDE"]) - _truth()
        z2.append(e @ np.linalg.solve(np.array(dev["covariance_deg2"]), e))
    assert 3.5 < np.mean(z2) < 6.5


def test_no_card_without_enough_headings_or_marks():
    rng = np.random.default_rng(2)
    four = [_result(H, rng) for H in (0, 90, 180, 270)]
    assert heading_deviation(four, list("abcd")) is None                      # four headings
    narrow = [_result(H, rng) for H in (0, 30, 60, 90, 120, 150)]
    assert heading_deviation(narrow, list("abcdef")) is None                  # 150 deg of span
    eight = [_result(H, rng) for H in np.arange(0.0, 360.0, 45.0)]
    del eight[3]["datum"]
    assert heading_deviation(eight, list("abcdefgh")) is None                 # a session without marks


# ------------------------------------------------------------------------------------------- end to end (slow)

SIM_CARD = (0.15, 0.30, -0.20, 0.10, -0.12)


def _simulated_with_marks(folder, heading_deg, seed):
    """A session with marks and the card SIM_CARD (one camera, 6 windows, blank images: the target pixels in
    pixels.csv as the true pixel + N(0, declared sigma), the error model under test here, not the extractor)."""
    from boresight.simulate import simulate_session
    from boresight.simulate.marks import MARKS_OVERRIDES
    truth = simulate_session(folder, preset="paper", seed=seed, camera_ids=("pan",), blank_images=True,
                             grid={"pan": (3, 2)}, ahrs_rate_hz=5.0, heading_deg=float(heading_deg),
                             ahrs_card_deg=SIM_CARD, **MARKS_OVERRIDES)
    write_noisy_pixels(folder, truth, np.random.default_rng(500 + seed))
    return truth


def _eight_headings_combined(tmp_path, simulated, first_seed):
    """(combine's dict of eight sessions made by ``simulated(folder, H, first_seed + k)`` on the headings
    H = 0, 45, ..., 315 deg and each solved, the last session's truth)."""
    from boresight.estimate.combine import combine_results
    from boresight.estimate.pipeline import solve_session
    from boresight.estimate.serialise import result_dict
    results, names = [], []
    for k, H in enumerate(np.arange(0.0, 360.0, 45.0)):
        folder = tmp_path / f"h{int(H)}"
        truth = simulated(folder, H, first_seed + k)
        results.append(result_dict(solve_session(folder)))
        names.append(folder.name)
    return combine_results(results, names=names), truth


@pytest.mark.slow
def test_eight_simulated_sessions_with_marks_give_the_card(tmp_path):
    from boresight.estimate.combine import format_combine
    cmb, truth = _eight_headings_combined(tmp_path, _simulated_with_marks, 20)
    mount_yaw = truth["datum"]["ahrs_mount_deg"][0]
    dev = cmb["ahrs_heading_deviation"]
    expected = np.array(SIM_CARD) + [mount_yaw, 0, 0, 0, 0]
    coef = np.array([dev["coefficients_deg"][k] for k in "ABCDE"])
    sig = np.array([dev["sigma_deg"][k] for k in "ABCDE"])
    assert np.all(np.abs(coef - expected) < 3 * sig), (coef, expected, sig)
    assert np.all(sig[1:] <= 0.06)
    assert "AHRS deviation card" in format_combine(cmb)


def _simulated_without_marks(folder, heading_deg, seed):
    """A session without marks whose magnetic AHRS (heading bias sigma 0.3 deg stated) has the card SIM_CARD: two
    cameras (pan, colour: the infrared's larger images would double the test's time), 3 x 2 targets each, blank
    images with the true pixels + N(0, declared sigma) in pixels.csv."""
    from boresight.simulate import simulate_session
    truth = simulate_session(folder, preset="paper", seed=seed, camera_ids=("pan", "colour"), blank_images=True,
                             grid=(3, 2), ahrs_rate_hz=5.0,
                             heading_deg=float(heading_deg), ahrs_card_deg=SIM_CARD,
                             ahrs_bias_sigma_deg=(0.3, 0.05, 0.05))
    write_noisy_pixels(folder, truth, np.random.default_rng(900 + seed))
    return truth


@pytest.mark.slow
def test_eight_simulated_sessions_without_marks_give_b_to_e_and_consistent_cameras(tmp_path):
    from boresight.estimate.combine import format_combine
    cmb, truth = _eight_headings_combined(tmp_path, _simulated_without_marks, 40)
    dev = cmb["ahrs_heading_deviation"]
    assert dev["source"] == "cameras" and dev["coefficients_deg"]["A"] is None
    coef = np.array([dev["coefficients_deg"][k] for k in "BCDE"])
    sig = np.array([dev["sigma_deg"][k] for k in "BCDE"])
    assert np.all(np.abs(coef - np.array(SIM_CARD[1:])) < 3 * sig), (coef, sig)
    assert np.all(sig <= 0.06)
    assert all(c["consistent"] for c in cmb["cameras"]), format_combine(cmb)
    # the card applied: each camera's combined angles within 3 sigma of its truth; the card's constant A stays in
    # every camera's yaw (it cannot be told from the mountings) and in its sigma (the AHRS heading-bias sigma)
    for c in cmb["cameras"]:
        t = truth["cameras"][c["id"]]
        err = np.array([c[f"{a}_deg"] - t[f"{a}_deg"] for a in ("yaw", "pitch", "roll")])
        assert np.all(np.abs(err) < 3 * np.array(list(c["sigma_deg"].values()))), (c["id"], err, c["sigma_deg"])
        assert c["sigma_deg"]["yaw"] > 0.2                      # the constant's 0.3 deg prior, not averaged down
    assert "A null" in format_combine(cmb)
