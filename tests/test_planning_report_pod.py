"""The planning report of a pod (issue 20): the pod's answer (each camera's sigma, its points, the floor marks)
comes first on page 1, the single-camera tables after it; the title names the session; the layout figure
states the camera's real frame size (the paper's pan camera: 1280 x 960 px, where the pinhole of its FOV and
IFOV would say 1280 x 965)."""

import matplotlib

matplotlib.use("Agg")

import re  # noqa: E402

import pytest  # noqa: E402

from boresight.cli import main  # noqa: E402
from boresight.formats.intrinsics import write_intrinsics  # noqa: E402
from boresight.planning.layout import target_layout  # noqa: E402
from boresight.reports import planning_report as R  # noqa: E402
from boresight.simulate import PAPER_CAMERAS  # noqa: E402

PAN, IR = PAPER_CAMERAS[0], PAPER_CAMERAS[2]


def _session(folder):
    folder.mkdir(parents=True)
    for cam in (PAN, IR):
        write_intrinsics(folder / "intrinsics" / f"{cam.id}.yaml", cam.intrinsics())
    (folder / "session.toml").write_text(
        'name = "plan"\ntime_scale = "GPST"\n\n[ahrs]\nfile = "ahrs.csv"\nheading_reference = "true"\n\n'
        '[[cameras]]\nid = "pan"\nintrinsics = "intrinsics/pan.yaml"\nnominal_ypr_deg = [-4.0, 0.0, -1.0]\n\n'
        '[[cameras]]\nid = "ir"\nintrinsics = "intrinsics/ir.yaml"\nnominal_ypr_deg = [1.0, 0.0, -1.0]\n')
    return folder


@pytest.fixture(scope="module")
def html(tmp_path_factory):
    root = tmp_path_factory.mktemp("podreport")
    out = root / "report"
    argv = ["plan", "--session", str(_session(root / "s")), "--gps-sigma-mm", "3", "--mc-trials", "0",
            "--posterior-steps", "0", "--report", str(out)]
    assert main(argv) == 0
    return (out / "planning.html").read_text(encoding="utf-8")


@pytest.mark.slow
def test_the_pods_answer_comes_first(html):
    first = {k: html.index(k) for k in ('id="pod_sigma"', 'id="pod_layout"', 'id="table2"', 'id="predicted"')}
    assert first['id="pod_sigma"'] < first['id="pod_layout"'] < first['id="table2"'] < first['id="predicted"']
    assert 'data-row="ir from pan"' in html


@pytest.mark.slow
def test_the_title_names_the_session(html):
    title = re.search(r"<title>(.*?)</title>", html).group(1)
    assert title == "Boresight test plan: plan (pan, ir)"         # the single camera's title: test_printed_paths.py


def test_the_layout_figure_states_the_real_frame_size():
    i = PAN.intrinsics()
    (h, v), ifov = i.fov_deg, i.ifov_deg
    layout = target_layout(15, h, v, ifov, 4.0)
    assert "965" in R.plot_layout(layout, h, v, ifov, 4.0).axes[0].get_title()       # the pinhole's
    assert "1280 x 960 px" in R.plot_layout(layout, h, v, ifov, 4.0, frame_px=(1280, 960)).axes[0].get_title()
