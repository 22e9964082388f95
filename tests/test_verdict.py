"""Verdicts against [requirements]: each check against hand-made camera dicts and limits, the nominal distance
against a rotation built by hand, the session verdict, the CLI overrides and result.json."""

from __future__ import annotations

import json

import numpy as np
import pytest

from boresight.errors import InputError
from boresight.estimate.verdict import (
    NO_REQUIREMENT,
    camera_verdict,
    check_text,
    failed_checks_text,
    nominal_distance_deg,
    override_requirements,
    session_verdict,
    with_requirements,
)
from boresight.formats.session_spec import RequirementsSpec
from boresight.geometry.attitude import M321


def rx(angle_deg):
    """Passive rotation about x by angle_deg, written out."""
    c, s = np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))
    return np.array([[1, 0, 0], [0, c, s], [0, -s, c]])


NOMINAL = (4.0, -1.0, -1.0)


def camera(cid="pan", sigma=(0.10, 0.08, 0.12), rms=0.3, n_used=20, extra_rotation_deg=0.3):
    M = rx(extra_rotation_deg) @ M321(*np.radians(NOMINAL))   # 0.3 deg about the optical axis from nominal
    return {"id": cid, "sigma_deg": dict(zip(("yaw", "pitch", "roll"), sigma)), "rms_deg": rms, "n_used": n_used,
            "M_cam_body": M.tolist()}


def by_name(verdict):
    return {c["name"]: c for c in verdict["checks"]}


def test_nominal_distance_is_the_rotation_angle():
    assert nominal_distance_deg(camera()["M_cam_body"], NOMINAL) == pytest.approx(0.3, abs=1e-9)
    # yaw alone: the angle is the yaw difference; two orthogonal small rotations add in quadrature
    assert nominal_distance_deg(M321(np.radians(2.5), 0, 0), (0, 0, 0)) == pytest.approx(2.5, abs=1e-9)
    M = rx(0.03) @ M321(0, np.radians(0.04), 0)
    assert nominal_distance_deg(M, (0, 0, 0)) == pytest.approx(0.05, abs=1e-6)


def test_no_requirement_is_not_a_pass():
    v = camera_verdict(camera(), RequirementsSpec(), NOMINAL)
    assert v["pass"] is None and v["reason"] == NO_REQUIREMENT and v["checks"] == []
    s = session_verdict([{"id": "pan", "verdict": v}], RequirementsSpec())
    assert s["pass"] is None and s["reason"] == NO_REQUIREMENT and s["cameras_failed"] == []
    assert s["requirements"] == {"sigma_deg": None, "max_rms_deg": None, "min_points": None,
                                 "nominal_tolerance_deg": None}


def test_each_check_at_its_limit():
    req = RequirementsSpec(sigma_deg=(0.11, 0.11, 0.11), max_rms_deg=0.3, min_points=21, nominal_tolerance_deg=0.5)
    v = camera_verdict(camera(), req, NOMINAL)
    checks = by_name(v)
    assert list(checks) == ["sigma_yaw_deg", "sigma_pitch_deg", "sigma_roll_deg", "rms_deg", "n_used",
                            "nominal_distance_deg"]
    assert [checks[k]["pass"] for k in checks] == [True, True, False, True, False, True]
    assert checks["sigma_roll_deg"]["value"] == 0.12 and checks["sigma_roll_deg"]["limit"] == 0.11
    assert checks["rms_deg"]["pass"] is True          # equal to the limit passes
    assert checks["n_used"] == {"name": "n_used", "value": 20, "limit": 21, "pass": False}
    assert isinstance(checks["n_used"]["value"], int)
    assert checks["nominal_distance_deg"]["value"] == pytest.approx(0.3, abs=1e-9)
    assert v["pass"] is False
    words = failed_checks_text(v)
    assert words == "1-sigma of roll 0.120 deg > 0.110 deg required; points used 20 < 21 required"
    # tighter tolerance than the 0.3 deg the camera is from nominal
    assert camera_verdict(camera(), RequirementsSpec(nominal_tolerance_deg=0.29), NOMINAL)["pass"] is False


def test_missing_uncertainty_fails_the_sigma_check():
    cam = camera()
    del cam["sigma_deg"]
    v = camera_verdict(cam, RequirementsSpec(sigma_deg=(1, 1, 1)), NOMINAL)
    assert v["pass"] is False and all(c["value"] is None and not c["pass"] for c in v["checks"])
    assert "not computed" in check_text(v["checks"][0])


def test_session_verdict_lists_failed_cameras():
    req = RequirementsSpec(max_rms_deg=0.35)
    cams = [{"id": i, "verdict": camera_verdict(camera(i, rms=r), req, NOMINAL)}
            for i, r in (("pan", 0.3), ("colour", 0.4), ("ir", 0.36))]
    s = session_verdict(cams, req)
    assert s["pass"] is False and s["cameras_failed"] == ["colour", "ir"]
    assert s["requirements"]["max_rms_deg"] == 0.35
    assert session_verdict(cams[:1], req)["pass"] is True


def test_overrides_replace_the_files_values_and_are_bounded():
    req = RequirementsSpec(max_rms_deg=0.5, min_points=10)
    new = override_requirements(req, max_rms_deg=0.2, sigma_deg=[0.1, 0.2, 0.3], min_points=None)
    assert new == RequirementsSpec(sigma_deg=(0.1, 0.2, 0.3), max_rms_deg=0.2, min_points=10)
    with pytest.raises(InputError, match=r"--require-max-rms-deg: 0 is outside \(0, 90\] deg"):
        override_requirements(req, max_rms_deg=0.0)
    with pytest.raises(InputError, match="--require-min-points: 1 is outside"):
        override_requirements(req, min_points=1)
    with pytest.raises(InputError, match="--require-sigma-deg"):
        override_requirements(req, sigma_deg=[0.1, -0.2, 0.3])


def test_result_json_carries_the_verdicts(paper_solution):
    """Requirements between the solved cameras' own values: exactly the checks on the wrong side fail."""
    from boresight.estimate.serialise import result_dict

    plain = result_dict(paper_solution)
    assert plain["verdict"]["pass"] is None and plain["verdict"]["reason"] == NO_REQUIREMENT
    assert all(c["verdict"]["pass"] is None for c in plain["cameras"])
    rms = {c["id"]: c["rms_deg"] for c in plain["cameras"]}
    worst = max(rms, key=rms.get)
    limit = (max(rms.values()) + sorted(rms.values())[-2]) / 2        # only the worst camera is above it
    data = result_dict(with_requirements(paper_solution, max_rms_deg=limit, min_points=3))
    assert data["verdict"]["pass"] is False and data["verdict"]["cameras_failed"] == [worst]
    assert data["verdict"]["requirements"]["max_rms_deg"] == limit
    for c in data["cameras"]:
        checks = by_name(c["verdict"])
        assert checks["rms_deg"]["pass"] == (c["rms_deg"] <= limit)
        assert checks["n_used"]["pass"] is True
    json.dumps(data, allow_nan=False)
    assert paper_solution.session.requirements == RequirementsSpec()       # the result was not changed


# ------------------------------------------------------------- the verdicts of a solved session (no solve here)

def _fake_result(req):
    """A stand-in for a SessionResult with what the verdict reads: two cameras of a session (pan nominal
    (0, 0, 0), turned 1 deg in yaw; ir without uncertainty) and one camera the session does not list (its
    nominal then defaults to (0, 0, 0)), each with sigma_deg, rms_deg, n_used and M_cam_body."""
    from types import SimpleNamespace as NS

    def cam(cid, sigma, rms, n, ypr):
        unc = None if sigma is None else NS(sigma_deg=dict(zip(("yaw", "pitch", "roll"), sigma)))
        return NS(id=cid, uncertainty=unc, rms_deg=rms, n_used=n, M_cam_body=M321(*np.radians(ypr)))

    cams = {"pan": cam("pan", (0.1, 0.1, 0.3), 0.20, 10, (1.0, 0.0, 0.0)),
            "ir": cam("ir", None, 0.10, 12, (0.0, 0.0, 0.0)),
            "spare": cam("spare", (0.1, 0.1, 0.1), 0.10, 12, (0.0, 0.0, 0.0))}
    session = NS(requirements=req, cameras=[NS(id="pan", nominal_ypr_deg=(0.0, 0.0, 0.0)),
                                            NS(id="ir", nominal_ypr_deg=(0.0, 0.0, 0.0))])
    return NS(session=session, cameras=cams)


REQ = RequirementsSpec(sigma_deg=(0.2, 0.2, 0.2), max_rms_deg=0.25, min_points=10, nominal_tolerance_deg=0.5)


def test_session_result_verdict_judges_each_camera_on_its_own_values():
    from boresight.estimate.verdict import session_result_verdict

    v = session_result_verdict(_fake_result(REQ), advice=False)
    checks = {cid: {c["name"]: (c["value"], c["pass"]) for c in cv["checks"]} for cid, cv in v["cameras"].items()}
    # pan: roll 1-sigma 0.3 > 0.2 and 1.0 deg from its nominal > 0.5; rms 0.20 <= 0.25; 10 points >= 10
    assert checks["pan"]["sigma_roll_deg"] == (0.3, False) and checks["pan"]["sigma_yaw_deg"] == (0.1, True)
    assert checks["pan"]["rms_deg"] == (0.2, True) and checks["pan"]["n_used"] == (10, True)
    assert checks["pan"]["nominal_distance_deg"][1] is False
    np.testing.assert_allclose(checks["pan"]["nominal_distance_deg"][0], 1.0, atol=1e-9)
    # ir: no uncertainty, so no sigma to judge: its sigma checks fail with no value
    assert all(checks["ir"][f"sigma_{a}_deg"] == (None, False) for a in ("yaw", "pitch", "roll"))
    assert checks["ir"]["rms_deg"] == (0.1, True) and checks["ir"]["n_used"] == (12, True)
    # spare: not listed in the session, judged against a nominal of (0, 0, 0): 0 deg away, passes
    assert checks["spare"]["nominal_distance_deg"] == (0.0, True) and v["cameras"]["spare"]["pass"] is True
    assert v["pass"] is False and v["cameras_failed"] == ["pan", "ir"]
    assert v["requirements"]["min_points"] == 10 and set(v["cameras"]) == {"pan", "ir", "spare"}
    assert not any("advice" in c for cv in v["cameras"].values() for c in cv["checks"])


def test_with_verdicts_adds_each_cameras_verdict_and_its_advice(monkeypatch):
    from boresight.estimate import advice
    from boresight.estimate.verdict import with_verdicts

    seen = []
    monkeypatch.setattr(advice, "check_advice", lambda check, cam: seen.append((check["name"], cam.id)) or
                        [{"action": f"fix {check['name']}", "predicted_deg": None}])
    result = _fake_result(REQ)
    data = {"schema": "x", "cameras": [{"id": "ir", "yaw_deg": 0.0}, {"id": "pan", "yaw_deg": 1.0}]}
    out = with_verdicts(data, result)
    assert [c["id"] for c in out["cameras"]] == ["ir", "pan"] and out["cameras"][1]["yaw_deg"] == 1.0
    assert out["cameras"][1]["verdict"]["pass"] is False and out["cameras"][0]["verdict"]["pass"] is False
    assert out["verdict"]["pass"] is False and out["verdict"]["cameras_failed"] == ["pan", "ir"]
    assert "cameras" not in out["verdict"] and out["schema"] == "x"
    rms = next(c for c in out["cameras"][1]["verdict"]["checks"] if c["name"] == "rms_deg")
    assert rms["advice"] == [{"action": "fix rms_deg", "predicted_deg": None}]
    assert ("sigma_roll_deg", "pan") in seen and ("n_used", "ir") in seen     # each check, its own camera


def test_no_requirement_is_said_in_these_words():
    # the text users' scripts and the batch index read (result.json verdict.reason)
    assert NO_REQUIREMENT == "no requirement stated"
    assert session_verdict([], RequirementsSpec())["reason"] == "no requirement stated"


@pytest.mark.parametrize("check, text", [
    ({"name": "sigma_roll_deg", "value": 0.3512, "limit": 0.3, "pass": False},
     "1-sigma of roll 0.351 deg > 0.300 deg required"),                        # the words
    ({"name": "sigma_yaw_deg", "value": None, "limit": 0.2, "pass": False},
     "1-sigma of yaw not computed > 0.200 deg required"),
    ({"name": "sigma_pitch_deg", "value": 0.1, "limit": 0.2, "pass": True},
     "1-sigma of pitch 0.100 deg <= 0.200 deg required"),
    ({"name": "rms_deg", "value": 0.31234, "limit": 0.3, "pass": False}, "rms residual 0.312 deg > 0.300 deg required"),
    ({"name": "nominal_distance_deg", "value": 1.0, "limit": 0.5, "pass": False},
     "distance from the nominal mounting 1.000 deg > 0.500 deg required"),
    ({"name": "n_used", "value": 12, "limit": 10, "pass": True}, "points used 12 >= 10 required"),
    ({"name": "n_used", "value": 3, "limit": 4, "pass": False}, "points used 3 < 4 required"),
    ({"name": "n_used", "value": None, "limit": 4, "pass": False}, "points used unknown < 4 required"),
])
def test_check_text_in_words(check, text):
    assert check_text(check) == text


def test_override_bounds_are_inclusive_where_declared_and_the_messages_exact():
    r = RequirementsSpec()
    # closed ends are accepted: min_points [2, 1000000], max_rms_deg (0, 90]
    assert override_requirements(r, min_points=2, max_rms_deg=90.0) == RequirementsSpec(max_rms_deg=90.0,
                                                                                          min_points=2)
    with pytest.raises(InputError) as e:
        override_requirements(r, min_points=1)
    assert str(e.value) == "--require-min-points: 1 is outside [2, 1000000]"          # no unit: nothing after
    with pytest.raises(InputError) as e:
        override_requirements(r, max_rms_deg=91.0)
    assert str(e.value) == "--require-max-rms-deg: 91 is outside (0, 90] deg"
    with pytest.raises(InputError) as e:                                              # not through argparse
        override_requirements(r, sigma_deg=(0.1, 0.2))
    assert str(e.value) == "--require-sigma-deg: give three values (yaw pitch roll), got 2"


def test_camera_values_are_what_the_docstring_lists():
    from boresight.estimate.verdict import camera_values

    cam = _fake_result(REQ).cameras["pan"]
    v = camera_values(cam)
    assert set(v) == {"id", "sigma_deg", "rms_deg", "n_used", "M_cam_body"} and v["id"] == "pan"
    assert v["sigma_deg"] == {"yaw": 0.1, "pitch": 0.1, "roll": 0.3} and v["n_used"] == 10
    assert camera_values(_fake_result(REQ).cameras["ir"])["sigma_deg"] is None


def test_an_unknown_requirement_is_named_with_the_known_ones():
    with pytest.raises(InputError) as e:
        override_requirements(RequirementsSpec(), zeta=1, max_rms=2)
    assert str(e.value) == ("max_rms, zeta: unknown requirement (known: sigma_deg, max_rms_deg, min_points, "
                            "nominal_tolerance_deg)")


def test_with_requirements_replaces_only_the_given_keys_of_a_frozen_result():
    import dataclasses

    @dataclasses.dataclass(frozen=True)
    class Session:
        requirements: RequirementsSpec
        name: str

    @dataclasses.dataclass(frozen=True)
    class Result:
        session: Session
        cameras: dict

    result = Result(Session(RequirementsSpec(max_rms_deg=0.5), "s"), {"pan": 1})
    assert with_requirements(result, sigma_deg=None, min_points=None) is result       # nothing given: as it was
    new = with_requirements(result, min_points=5, sigma_deg=None)
    assert new.session.requirements == RequirementsSpec(max_rms_deg=0.5, min_points=5)
    assert new.session.name == "s" and new.cameras == {"pan": 1}
    assert result.session.requirements == RequirementsSpec(max_rms_deg=0.5)            # the original unchanged
