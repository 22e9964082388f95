"""The CLI's one ``load_result`` (result.json read through formats, a report folder, a session folder solved
first), the ``--require-*`` options registered from the requirement keys, and the Monte Carlo draws added to
an uncertainty without rebuilding it."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from boresight.cli import build_parser, main
from boresight.cli.common import load_result
from boresight.cli.requirements import requirement_overrides
from boresight.errors import InputError
from boresight.estimate.uncertainty import CameraUncertainty, with_monte_carlo
from boresight.formats.result_json import read_result_json
from boresight.formats.session_spec import RequirementsSpec


def _result():
    """A minimal result.json: one camera 10 deg in yaw with its intrinsics."""
    c, s = np.cos(np.radians(10)), np.sin(np.radians(10))
    return {"schema": "boresight.result/1", "session": "s1",
            "cameras": [{"id": "pan", "yaw_deg": 10.0, "pitch_deg": 0.0, "roll_deg": 0.0,
                         "M_cam_body": [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]],
                         "covariance_deg2": (np.eye(3) * 1e-4).tolist(),
                         "intrinsics": {"image_width": 640, "image_height": 480,
                                        "camera_matrix": [[800.0, 0, 320], [0, 800.0, 240], [0, 0, 1]],
                                        "distortion_coefficients": [0.0, 0.0, 0.0, 0.0, 0.0]}}]}


def test_load_result_reads_files_and_report_folders_and_names_what_it_refuses(tmp_path):
    data = _result()
    (tmp_path / "report").mkdir()
    (tmp_path / "report" / "result.json").write_text(json.dumps(data))
    assert load_result(tmp_path / "report" / "result.json") == data
    assert load_result(tmp_path / "report") == data
    assert read_result_json(tmp_path / "report" / "result.json") == data
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="empty: neither a session folder .* nor a report folder"):
        load_result(tmp_path / "empty")
    (tmp_path / "other.json").write_text(json.dumps({"schema": "boresight.compare/1"}))
    with pytest.raises(InputError, match=r"other.json: schema: not a result.json: schema 'boresight.compare/1'"):
        load_result(tmp_path / "other.json")
    (tmp_path / "broken.json").write_text('{"schema":\n')
    with pytest.raises(InputError, match=r"broken.json: not a result.json: invalid JSON \(.*line 2"):
        load_result(tmp_path / "broken.json")
    with pytest.raises(InputError, match="missing.json: neither a session folder nor a result.json"):
        load_result(tmp_path / "missing.json")


def test_export_takes_a_result_file_without_solving(tmp_path, capsys):
    """`boresight export` of a result.json file (nothing solved): OpenCV's R_cv_body is the result's rotation
    seen from OpenCV's optical frame, the permutation written out here."""
    (tmp_path / "result.json").write_text(json.dumps(_result()))
    assert main(["export", str(tmp_path / "result.json"), "--format", "opencv", "--out", str(tmp_path / "out")]) == 0
    assert "wrote" in capsys.readouterr().out
    import cv2
    fs = cv2.FileStorage(str(tmp_path / "out" / "pan.yaml"), cv2.FILE_STORAGE_READ)
    R = fs.getNode("R_cv_body").mat()
    fs.release()
    c, s = np.cos(np.radians(10)), np.sin(np.radians(10))
    M_cam_body = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    M_cv_cam = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])   # x right, y down, z forward
    np.testing.assert_allclose(R, M_cv_cam @ M_cam_body, atol=1e-12)


def test_every_requirement_key_is_a_require_option():
    keys = [f.name for f in dataclasses.fields(RequirementsSpec)]
    argv = ["solve", "s"]
    given = {}
    for k, f in zip(keys, dataclasses.fields(RequirementsSpec)):
        flag = "--require-" + k.replace("_", "-")
        if f.metadata["kind"] == "triple":
            argv += [flag, "0.1", "0.2", "0.3"]
            given[k] = [0.1, 0.2, 0.3]
        elif f.metadata["kind"] == "integer":
            argv += [flag, "7"]
            given[k] = 7
        else:
            argv += [flag, "0.5"]
            given[k] = 0.5
    args = build_parser().parse_args(argv)
    assert requirement_overrides(args) == given
    assert requirement_overrides(build_parser().parse_args(["solve", "s"])) == {}


def test_monte_carlo_draws_are_added_without_recomputing():
    rng = np.random.default_rng(4)
    J = {"pixel": np.ones((3, 2))}
    u = CameraUncertainty(sigma_deg={"yaw": 0.1, "pitch": 0.2, "roll": 0.3}, covariance_deg2=np.eye(3),
                          error_budget_deg={}, chi_square={}, observability={}, sigma_axes_deg={},
                          covariance_axes_deg2=np.eye(3), warnings=("w",), J_euler=J, J_axes=J)
    draws = rng.normal(0.0, [1e-3, 2e-3, 3e-3], (500, 3))
    v = with_monte_carlo(u, draws)
    assert v.mc_trials == 500 and v.mc_draws_rad is draws
    want = np.degrees(np.sqrt(((draws - draws.mean(0)) ** 2).sum(0) / 499))
    np.testing.assert_allclose([v.mc_sigma_deg[a] for a in ("yaw", "pitch", "roll")], want, rtol=1e-12)
    assert v.sigma_deg == u.sigma_deg and v.warnings == ("w",) and v.J_euler is J and v.J_axes is J
    assert u.mc_trials == 0 and u.mc_sigma_deg is None   # frozen: the analytic one is unchanged
