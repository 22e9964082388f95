"""`solve --posterior` without self-warnings: the sampler runs in chunks until its chain (first quarter discarded)
is 50 autocorrelation times long, stops there, warns only when the cap stopped it; solve's table prints the 68 %
and 95 % intervals; --help states the default as it is."""

from __future__ import annotations

import dataclasses

import pytest
from test_uncertainty import errors, make_obs

from boresight.estimate.posterior import posterior_result
from boresight.progress import NullProgress


@pytest.fixture(scope="module")
def obs_M():
    obs, M = make_obs(ypr_cam_deg=(0.85, 0.29, -1.27), ypr_body_deg=(123.4, 0.8, -0.4), target_sigma_m=0.01,
                      camera_sigma_m=0.004, noise_deg=(0.01, 0.003, 0.003))
    return errors(dataclasses.replace(obs, declination_sigma_deg=0.05), bias=(0.1, 0.05, 0.05), pixel=0.2), M


class Counter(NullProgress):
    def __init__(self):
        self.n = 0

    def update(self, n=1):
        self.n += n


@pytest.mark.slow
def test_runs_until_50_autocorrelation_times_and_warns_only_at_the_cap(obs_M):
    obs, M = obs_M
    bar = Counter()
    post, warning = posterior_result(obs, M, n_steps=40000, chunk=500, progress=bar)
    assert warning is None and post["converged"] is True
    done = post["n_steps"]
    assert bar.n == done and done % 500 == 0 and done < 40000
    # emcee's integrated autocorrelation time on the kept chain (posterior_summary): at least 50 of them
    assert done - done // 4 >= 50 * max(post["autocorr_time"].values())
    post, warning = posterior_result(obs, M, n_steps=300, chunk=100)
    assert post["converged"] is False and post["n_steps"] == 300
    assert "cap of 300 steps" in warning and "--posterior-steps" in warning


def test_table_prints_the_intervals_and_help_states_the_default(capsys):
    from boresight.cli import main
    from boresight.cli.table import posterior_lines

    post = {a: {"mean": 1.0, "ci68": [0.9, 1.1], "ci95": [0.8, 1.2]} for a in ("yaw", "pitch", "roll")}
    post.update(autocorr_time={"yaw": 40.0, "pitch": 30.0, "roll": 45.0}, n_steps=3000, n_walkers=32)
    lines = posterior_lines(post)
    assert lines[0] == "  posterior 68 %: yaw [0.900, 1.100]   pitch [0.900, 1.100]   roll [0.900, 1.100]"
    assert lines[1].startswith("  posterior 95 %: yaw [0.800, 1.200]")
    with pytest.raises(SystemExit):
        main(["solve", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "default 20000" in text and "50 autocorrelation times" in text and "about 50" not in text
