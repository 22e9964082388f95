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
