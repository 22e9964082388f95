"""Shared fixtures: simulated sessions are made once per test run (they take a few seconds each).

Hypothesis runs derandomised by default (profile "ci"): every run, CI's included, tries the same examples
(a function of each test's source and the Hypothesis version), so a failure reproduces and a green run means
the same thing twice; no example database is read or written. Regressions found while exploring are pinned
with ``@example``. ``HYPOTHESIS_PROFILE=dev`` explores with fresh random examples and the local ``.hypothesis/``
database (git-ignored). See docs/testing.md.
"""

import json
import os

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
settings.register_profile("dev", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="session")
def paper_session(tmp_path_factory):
    """The paper preset, seed 1: (folder, truth dict)."""
    from boresight.simulate import simulate_session  # imported here: test runs of the pure math stay light
    out = tmp_path_factory.mktemp("paper") / "session"
    simulate_session(out, preset="paper", seed=1)
    return out, json.loads((out / "truth.json").read_text())


@pytest.fixture(scope="session")
def paper_solution(paper_session):
    from boresight.estimate.pipeline import solve_session
    return solve_session(paper_session[0])
