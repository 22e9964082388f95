"""Shared fixtures: simulated sessions are made once per test run (they take a few seconds each)."""

import json

import pytest

from boresight.simulate import simulate_session


@pytest.fixture(scope="session")
def paper_session(tmp_path_factory):
    """The paper preset, seed 1: (folder, truth dict)."""
    out = tmp_path_factory.mktemp("paper") / "session"
    simulate_session(out, preset="paper", seed=1)
    return out, json.loads((out / "truth.json").read_text())


@pytest.fixture(scope="session")
def paper_solution(paper_session):
    from boresight.estimate.pipeline import solve_session
    return solve_session(paper_session[0])
