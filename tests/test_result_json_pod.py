"""The one result.json reader (formats.result_json) on the pod's parts of a result (issue 30): ``relative[]``,
``session_covariance_deg2``, ``acquisitions[]`` and ``verdict``. Each hostile case is refused by
read_result_json naming the JSON path, and by compare, combine and export in one line naming the file and the
path (exit 2, nothing written); before, they ended in ValueError / AttributeError / LinAlgError or, for a 1x1
relative covariance, in a silently wrong sigma with exit 0."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_compare_pod import S, drawn

from boresight.cli import main
from boresight.errors import InputError
from boresight.formats.result_json import read_result_json


def pod(name="a"):
    return drawn(name, S, None, e=np.zeros(9))


def _set(path, value):
    def change(r):
        *head, last = path
        node = r
        for k in head:
            node = node[k]
        node[last] = value
    return change


def _eig_neg(r):
    C = np.array(r["relative"][1]["covariance_deg2"])
    C[0, 0] = -0.01                                        # a negative variance
    r["relative"][1]["covariance_deg2"] = C.tolist()


def _non_psd_session(r):
    Sx = np.array(r["session_covariance_deg2"])
    Sx[0, 3] = Sx[3, 0] = 10.0                             # symmetric, far outside sqrt(S00 S33): indefinite
    r["session_covariance_deg2"] = Sx.tolist()


CASES = {
    "relative 1x1 covariance": (_set(("relative", 0, "covariance_deg2"), [[1.0]]), "relative[0].covariance_deg2",
                                "must be a 3x3 array"),
    "relative negative variance": (_eig_neg, "relative[1].covariance_deg2", "not positive definite"),
    "relative zero covariance": (_set(("relative", 2, "covariance_deg2"), np.zeros((3, 3)).tolist()),
                                 "relative[2].covariance_deg2", "not positive definite"),
    "relative integers": (_set(("relative",), [1, 2, 3]), "relative[0]", "must be an object, got int"),
    "relative an object": (_set(("relative",), {"from": "pan"}), "relative", "must be a list"),
    "relative unknown camera": (_set(("relative", 0, "to"), "nose"), "relative[0].to",
                                "is not a camera id of this result"),
    "relative to itself": (_set(("relative", 0, "to"), "pan"), "relative[0]", "relative to itself"),
    "relative angle a string": (_set(("relative", 0, "yaw_deg"), "7"), "relative[0].yaw_deg", "is not a number"),
    "relative asymmetric": (_set(("relative", 0, "covariance_deg2"), [[0.01, 0.005, 0], [0, 0.01, 0], [0, 0, 0.01]]),
                            "relative[0].covariance_deg2", "not symmetric"),
    "session covariance not PSD": (_non_psd_session, "session_covariance_deg2", "not positive definite"),
    "session covariance zero": (_set(("session_covariance_deg2",), np.zeros((9, 9)).tolist()),
                                "session_covariance_deg2", "not positive definite"),
    "session covariance 3x3": (_set(("session_covariance_deg2",), np.eye(3).tolist()), "session_covariance_deg2",
                               "must be a 9x9 array"),
    "acquisitions integers": (_set(("acquisitions",), [1, 2]), "acquisitions[0]", "must be an object"),
    "acquisition used a string": (_set(("acquisitions",), [{"id": "1", "used": "yes"}]), "acquisitions[0].used",
                                  "true or false"),
    "verdict a string": (_set(("verdict",), "PASS"), "verdict", "must be an object"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_reader_names_the_json_path(tmp_path, name):
    change, field, words = CASES[name]
    r = pod()
    change(r)
    p = tmp_path / "result.json"
    p.write_text(json.dumps(r))
    with pytest.raises(InputError) as e:
        read_result_json(p)
    assert e.value.file == str(p) and e.value.field == field and words in e.value.message, str(e.value)


@pytest.mark.parametrize("command", ["compare", "combine", "export"])
def test_commands_refuse_in_one_line(tmp_path, capsys, command):
    ok = tmp_path / "ok.json"
    ok.write_text(json.dumps(pod("ok")))
    for k, name in enumerate(CASES):
        change, field, words = CASES[name]
        r = pod("bad")
        change(r)
        bad = tmp_path / f"bad{k}.json"
        bad.write_text(json.dumps(r))
        out = tmp_path / f"out{k}"
        argv = {"compare": ["compare", str(ok), str(bad), "--json", str(out)],
                "combine": ["combine", str(bad), str(ok), "--json", str(out)],
                "export": ["export", str(bad), "--format", "urdf", "--out", str(out)]}[command]
        assert main(argv) == 2, name
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"{bad}: {field}: " in err and words in err, (name, err)
        assert not out.exists()


def test_the_pan_colour_sigma_is_not_broadcast(tmp_path, capsys):
    """Before: [[1.0]] broadcast to 3x3, the pair's sigma printed 1.00 deg instead of ~0.08, exit 0."""
    a, b = pod("a"), pod("b")
    b["relative"][0]["covariance_deg2"] = [[1.0]]
    pa, pb = tmp_path / "a.json", tmp_path / "b.json"
    pa.write_text(json.dumps(a))
    pb.write_text(json.dumps(b))
    assert main(["compare", str(pa), str(pb)]) == 2
    assert f"{pb}: relative[0].covariance_deg2: must be a 3x3 array" in capsys.readouterr().err


def test_an_honest_pod_result_passes(tmp_path, capsys):
    pa, pb = tmp_path / "a.json", tmp_path / "b.json"
    pa.write_text(json.dumps(pod("a")))
    pb.write_text(json.dumps(drawn("b", S, None, e=np.zeros(9), move={"colour": (0.5, 0, 0)})))
    assert main(["compare", str(pa), str(pb)]) == 0
    assert "colour moved relative to the other cameras" in capsys.readouterr().out


def test_the_demo_result_passes_the_reader():
    from pathlib import Path
    demo = Path("/work/baseline/demo-result.json")
    if not demo.exists():
        pytest.skip("no demo result on this machine")
    r = read_result_json(demo)
    assert len(r["relative"]) == 3 and np.array(r["session_covariance_deg2"]).shape == (9, 9)
