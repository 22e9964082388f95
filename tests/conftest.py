"""Shared fixtures: simulated sessions are made once per test run (they take a few seconds each) and shared
across test files and pytest-xdist workers through an on-disk cache keyed by their parameters.

Hypothesis runs derandomised by default (profile "ci"): every run, CI's included, tries the same examples
(a function of each test's source and the Hypothesis version), so a failure reproduces and a green run means
the same thing twice; no example database is read or written. Regressions found while exploring are pinned
with ``@example``. ``HYPOTHESIS_PROFILE=dev`` explores with fresh random examples and the local ``.hypothesis/``
database (git-ignored). See docs/testing.md.
"""

import fcntl
import hashlib
import json
import os

import pytest
from hypothesis import settings

# make test runs one worker per core: each worker (and each command it starts) keeps to one BLAS and one
# OpenCV thread, else two workers' thread pools (2 x 2 OpenBLAS pools and OpenCV's) fight over two cores.
if os.environ.get("PYTEST_XDIST_WORKER"):
    for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[_var] = "1"
    import cv2
    from threadpoolctl import threadpool_limits

    cv2.setNumThreads(1)
    threadpool_limits(limits=1)

settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
settings.register_profile("dev", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="session")
def simulated(tmp_path_factory):
    """``simulated(preset=..., seed=..., **overrides) -> (folder, truth dict)``: ``simulate_session`` once per
    test run for each set of arguments, whichever test file or xdist worker asks first (a file lock per key;
    the others wait and reuse the folder). The folder is shared: a test that changes it must copy it first."""
    from boresight.simulate import simulate_session  # imported here: test runs of the pure math stay light

    # under xdist every worker has its own basetemp inside one run directory: the cache sits beside them
    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent
    cache = root / "simulated"
    cache.mkdir(exist_ok=True)

    def make(preset="paper", seed=0, **overrides):
        key = repr((preset, seed, sorted(overrides.items())))
        name = f"{preset}-{seed}-{hashlib.sha1(key.encode()).hexdigest()[:12]}"
        folder, done = cache / name / "session", cache / f"{name}.done"
        with open(cache / f"{name}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if not done.exists():
                simulate_session(folder, preset=preset, seed=seed, overwrite=True, **overrides)
                done.write_text(key)
        return folder, json.loads((folder / "truth.json").read_text())

    return make


@pytest.fixture(scope="session")
def paper_session(simulated):
    """The paper preset, seed 1: (folder, truth dict)."""
    return simulated(preset="paper", seed=1)


@pytest.fixture(scope="session")
def paper_solution(paper_session):
    from boresight.estimate.pipeline import solve_session
    return solve_session(paper_session[0])


#: fixtures that make a test end to end (a solved session with its Monte Carlo): such a test is ``slow``
SLOW_FIXTURES = ("paper_solution", "fed", "two")   # fed: test_watch's session fed and watched; two: test_reading_side's


#: the longest test files, longest first (seconds on an idle 2-core machine, docs/testing.md). make test's
#: workers take whole files in collection order (--dist loadscope --no-loadscope-reorder; xdist's own order is
#: by number of tests): started first, the long files do not finish alone at the end of the run while the other
#: core idles. A file missing here only runs later.
LONGEST_FIRST = ("test_print", "test_report_reuse", "test_identify", "test_coverage", "test_posterior",
                 "test_pipeline", "test_report",
                 "test_mountings", "test_compare_pod", "test_report_browser", "test_hostile", "test_reading_side",
                 "test_input_door", "test_report_counts", "test_deviation", "test_combine_many",
                 "test_planning_report", "test_exit_codes", "test_planning_report_pod", "test_posterior_chunks",
                 "test_fuzz", "test_rosbag", "test_compare", "test_readme_numbers", "test_bad_sessions", "test_pod")


def pytest_collection_modifyitems(config, items):
    """``slow`` on every test that uses a fixture of :data:`SLOW_FIXTURES` (``make test-fast`` deselects them);
    the files of :data:`LONGEST_FIRST` moved to the front (each file's tests keep their order)."""
    for item in items:
        if any(f in getattr(item, "fixturenames", ()) for f in SLOW_FIXTURES):
            item.add_marker(pytest.mark.slow)
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.module.__name__.rsplit(".", 1)[-1], len(rank)))
