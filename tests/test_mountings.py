"""End to end with mountings far from identity and the heading references the paper's test never had.

Every other session of the suite has its cameras within 4 deg of the AHRS axes, the aircraft at heading
123.4 deg and a numeric declination; there a transposed ``M_cam_body``, an arithmetic mean of headings or
a wrong declination sign hardly shows. Here each scenario is simulated for ``SEEDS`` (one camera, 4 x 3
targets; ``boresight.simulate`` designs the targets along each camera's own axis and states
``nominal_ypr_deg`` = truth rounded to 1 deg), solved by the pipeline, and checked against the simulator's
truth.json:

* ``side-60-25-5``:   yaw 60, pitch -25, roll 5 (side-looking and oblique), magnetic heading, numeric
                      declination;
* ``side-85-wmm``:    yaw 85 (looking along the right wing), ``declination_deg = "wmm"`` at a site where
                      WMM2025 gives +4.2 deg; the true declination is WMM's + N(0, WMM's own sigma), drawn
                      here, so the session carries exactly the declination error the model declares;
* ``oblique-north``:  pitch -35, parked facing north (true heading 0.02 deg) at a site where the
                      declination is ~0, so the logged magnetic heading crosses 0/360 in every window;
* ``nadir-true``:     pitch -88 (yaw and roll nearly the same axis: compared as rotations, not per Euler
                      angle), ``heading_reference = "true"`` and the true heading crossing 0/360.

Statistics (the tolerances come from the chi-square distribution, not from the seeds; the false-failure
probability of each test is given with it, ~1e-3 or less for the whole file; docs/testing.md):

* the rotation error vector ``e`` of ``M_est M_true^T`` against the covariance the result states (its
  Euler covariance mapped to rotation vectors): ``d2 = e^T C^-1 e`` ~ chi2(3) per seed;
* the chi-square of the residuals summed over the seeds ~ chi2(sum of dof);
* the points rejected as outliers by a correct model: Binomial(points, P(chi2(2) > 4^2) = 3.4e-4).

The expected values come from truth.json, scipy's ``Rotation`` and pygeomag called here, never from the
pipeline's own numbers. ``test_*_has_teeth`` re-solve one session with one known bug patched in and check
that the statistic above rejects it.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import tomllib

import numpy as np
import pytest
import tomli_w
from scipy import stats
from scipy.spatial.transform import Rotation

from boresight.errors import InputError, SolveError
from boresight.estimate.pipeline import solve_session
from boresight.estimate.serialise import result_dict
from boresight.simulate import make_config, simulate_session

pytestmark = pytest.mark.slow  # end to end (docs/testing.md: make test-fast deselects it)

SEEDS = (1, 2, 3, 4, 5)
GRID = (4, 3)
START = "2026-06-15T08:30:00"  # the simulator's default session start (inside WMM2025's validity)
SITE = (41.116, 14.178, 70.0)  # the simulator's default site (lat, lon deg, h m): WMM2025 gives +4.2 deg
AGONIC_LON = -5.835  # at lat 41.116 on START, WMM2025's declination is ~0 here (-0.00 deg)
SMALL_HEADING_BIAS = (0.02, 0.05, 0.05)  # keeps the mean logged heading within the noise of 0/360

P_SEED = 2e-5  # tail probability of one seed's d2
P_SUM = 1e-4  # each tail of a sum over the seeds
P_REJECT = math.exp(-4.0 ** 2 / 2)  # a 2-D normalised residual of a correct model beyond 4 sigma


@dataclasses.dataclass(frozen=True)
class Scenario:
    ypr_deg: tuple[float, float, float]
    heading: str  # "numeric" | "wmm" | "true": what session.toml says about the heading
    sim: dict = dataclasses.field(default_factory=dict)
    north: bool = False  # the logged heading crosses 0/360 in every window
    singular: bool = False  # Euler yaw and roll nearly the same axis: no per-angle check


SCENARIOS = {
    "side-60-25-5": Scenario((60.0, -25.0, 5.0), "numeric"),
    "side-85-wmm": Scenario((85.0, -8.0, 3.0), "wmm"),
    "oblique-north": Scenario((-20.0, -35.0, 8.0), "numeric", north=True,
                              sim=dict(lon_deg=AGONIC_LON, heading_deg=0.02, ahrs_bias_sigma_deg=SMALL_HEADING_BIAS)),
    "nadir-true": Scenario((30.0, -88.0, 0.0), "true", north=True, singular=True,
                           sim=dict(heading_deg=0.02, declination_deg=0.0, declination_sigma_deg=0.0,
                                    ahrs_bias_sigma_deg=SMALL_HEADING_BIAS)),
}


# ------------------------------------------------------------------------------------------ helpers

def M321(ypr_deg) -> np.ndarray:
    """M_cam_body of 3-2-1 angles (deg) from scipy (docs/architecture.md), not from boresight."""
    return Rotation.from_euler("ZYX", ypr_deg, degrees=True).as_matrix().T


def rotvec_deg(M) -> np.ndarray:
    return Rotation.from_matrix(M).as_rotvec(degrees=True)


def rotvec_covariance(ypr_deg, cov_deg2) -> np.ndarray:
    """The Euler-angle covariance mapped to the rotation vector of M321(ypr) M321(ypr_est)^T at ypr_est."""
    J = np.empty((3, 3))
    for k in range(3):
        h = np.zeros(3)
        h[k] = 1e-4
        J[:, k] = (rotvec_deg(M321(np.add(ypr_deg, h)) @ M321(ypr_deg).T)
                   - rotvec_deg(M321(np.subtract(ypr_deg, h)) @ M321(ypr_deg).T)) / 2e-4
    return J @ np.asarray(cov_deg2) @ J.T


def wrap180(a):
    return (np.asarray(a, float) + 180.0) % 360.0 - 180.0


def decimal_year(iso: str) -> float:
    t = np.datetime64(iso, "s")
    y0 = t.astype("datetime64[Y]")
    return 1970 + y0.astype(int) + float((t - y0.astype("datetime64[s]")) / ((y0 + 1).astype("datetime64[s]")
                                                                           - y0.astype("datetime64[s]")))


def wmm(lat_deg, lon_deg, h_m, iso=START):
    """(declination, its 1-sigma by WMM2025's published formula sqrt(0.26^2 + (5417 nT / H)^2)), deg."""
    from pygeomag import GeoMag
    r = GeoMag(coefficients_file="wmm/WMM_2025.COF").calculate(glat=lat_deg, glon=lon_deg, alt=h_m / 1000.0,
                                                             time=decimal_year(iso))
    return float(r.d), float(math.hypot(0.26, 5417.0 / r.h))


def rewrite_toml(folder, edit) -> None:
    doc = tomllib.loads((folder / "session.toml").read_text())
    edit(doc)
    (folder / "session.toml").write_text(tomli_w.dumps(doc))


@dataclasses.dataclass
class Run:
    name: str
    seed: int
    folder: object
    truth: dict
    result: dict

    @property
    def cam(self) -> dict:
        return self.result["cameras"][0]

    @property
    def cam_truth(self) -> dict:
        return self.truth["cameras"][self.cam["id"]]


def simulate(folder, name: str, seed: int) -> dict:
    """Write scenario ``name`` for ``seed`` into ``folder`` (session.toml edited as the scenario says)."""
    sc = SCENARIOS[name]
    pan = make_config("paper", camera_ids=("pan",)).cameras[0]
    kw = dict(sc.sim)
    if sc.heading == "wmm":  # the real declination differs from WMM's by WMM's own error
        d, s = wmm(*SITE)
        kw["declination_deg"] = d + s * np.random.default_rng([7, seed]).standard_normal()
    truth = simulate_session(folder, preset="paper", seed=seed, grid=GRID,
                             cameras=(dataclasses.replace(pan, ypr_deg=sc.ypr_deg),), **kw)
    if sc.heading == "wmm":
        def edit(doc):
            doc["ahrs"]["declination_deg"] = "wmm"
            del doc["errors"]["declination_sigma_deg"]  # WMM's own uncertainty applies
        rewrite_toml(folder, edit)
    elif sc.heading == "true":
        assert truth["declination_true_deg"] == 0.0 == truth["declination_stated_deg"]

        def edit(doc):
            doc["ahrs"] = {"file": doc["ahrs"]["file"], "heading_reference": "true"}
            del doc["errors"]["declination_sigma_deg"]
        rewrite_toml(folder, edit)
    return truth


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """runs(name) -> [Run per seed], simulated and solved once per module."""
    cache: dict[str, list[Run]] = {}

    def get(name: str) -> list[Run]:
        if name not in cache:
            out = []
            for seed in SEEDS:
                folder = tmp_path_factory.mktemp(f"{name}-{seed}") / "session"
                truth = simulate(folder, name, seed)
                out.append(Run(name, seed, folder, truth, result_dict(solve_session(folder))))
            cache[name] = out
        return cache[name]
    return get


def d2_of(run: Run) -> float:
    """Mahalanobis distance^2 of the rotation error against the covariance the result states."""
    c = run.cam
    ypr = [c["yaw_deg"], c["pitch_deg"], c["roll_deg"]]
    t = run.cam_truth
    e = rotvec_deg(np.asarray(c["M_cam_body"]) @ M321([t["yaw_deg"], t["pitch_deg"], t["roll_deg"]]).T)
    C = rotvec_covariance(ypr, c["covariance_deg2"])
    return float(e @ np.linalg.solve(C, e))


def expected_heading(run: Run, sc: Scenario) -> float:
    """True heading the pipeline should use in every window: truth + AHRS bias + declination error."""
    t = run.truth
    applied = {"numeric": t["declination_stated_deg"], "true": 0.0,
               "wmm": wmm(*SITE, iso=t["acquisitions"][0]["start"])[0]}[sc.heading]
    return (t["attitude_true_deg"]["heading"] + t["ahrs_bias_deg"]["heading"]
            + applied - t["declination_true_deg"])


def chi2_bounds(dof: int, p: float = P_SUM) -> tuple[float, float]:
    return float(stats.chi2.ppf(p, dof)), float(stats.chi2.isf(p, dof))


def max_rejections(n_points: int, p_false: float = 2e-4) -> int:
    """Smallest k with P(Binomial(n_points, P_REJECT) > k) < p_false."""
    return int(stats.binom.ppf(1.0 - p_false, n_points, P_REJECT))


# ------------------------------------------------------------------------------------------ tests

@pytest.mark.parametrize("name", SCENARIOS)
def test_scenario_is_what_it_claims(runs, name):
    """The preconditions: mounting, nominal within 1 deg, heading crossing north, AHRS true or magnetic."""
    sc = SCENARIOS[name]
    for run in runs(name):
        doc = tomllib.loads((run.folder / "session.toml").read_text())
        t = run.cam_truth
        assert [t["yaw_deg"], t["pitch_deg"], t["roll_deg"]] == list(sc.ypr_deg)
        nominal = doc["cameras"][0]["nominal_ypr_deg"]
        angle = np.linalg.norm(rotvec_deg(M321(nominal) @ M321(sc.ypr_deg).T))
        assert angle < 1.0
        assert doc["ahrs"]["heading_reference"] == ("true" if sc.heading == "true" else "magnetic")
        assert doc["ahrs"].get("declination_deg") == {"wmm": "wmm", "true": None}.get(
            sc.heading, run.truth["declination_stated_deg"])
        assert ("declination_sigma_deg" in doc["errors"]) == (sc.heading == "numeric")
        # the AHRS log: heading true + bias (+ noise) - the true declination; with "true" no declination
        lines = (run.folder / "ahrs.csv").read_text().splitlines()[1:]
        times = np.array([np.datetime64(ln.split(",")[0]) for ln in lines])
        hdg = np.array([float(ln.split(",")[1]) for ln in lines])
        logged = run.truth["attitude_true_deg"]["heading"] + run.truth["ahrs_bias_deg"]["heading"] - (
            0.0 if sc.heading == "true" else run.truth["declination_true_deg"])
        for a in run.truth["acquisitions"]:
            w = hdg[(times >= np.datetime64(a["start"])) & (times <= np.datetime64(a["end"]))]
            mean = np.degrees(np.arctan2(np.sin(np.radians(w)).mean(), np.cos(np.radians(w)).mean()))
            assert abs(wrap180(mean - logged)) < 0.015, a["id"]
            if sc.north:
                assert (w > 359.0).any() and (w < 1.0).any(), f"{a['id']}: the logged heading does not cross 0/360"
        if sc.heading == "true":
            assert run.truth["declination_true_deg"] == 0.0  # so the logged heading is the true heading


@pytest.mark.parametrize("name", SCENARIOS)
def test_every_target_is_found_and_no_good_point_is_rejected(runs, name):
    """A transposed M_cam_body in the pixel prediction loses the targets; one in the point covariances
    rejects good points (7 of 15 at 60/-25/5). A correct model rejects at most a rare 4-sigma point:
    the allowance makes P(false failure) < 2e-4 over the seeds."""
    rejected = 0
    for run in runs(name):
        seen = [a["id"] for a in run.truth["acquisitions"] if run.cam["id"] in a["images"]]
        assert [p["acquisition"] for p in run.cam["points"]] == seen
        assert all(p["pixel_source"] == "extracted" and p["u_px"] is not None for p in run.cam["points"])
        bad = [p for p in run.cam["points"] if not p["used"]]
        assert all(p["reason"].startswith("outlier:") for p in bad), [p["reason"] for p in bad]
        rejected += len(bad)
    n_points = sum(len(r.cam["points"]) for r in runs(name))
    assert rejected <= max_rejections(n_points), f"{rejected} good points of {n_points} rejected as outliers"


@pytest.mark.parametrize("name", SCENARIOS)
def test_mounting_agrees_with_truth_within_its_covariance(runs, name):
    """d2 of each seed < chi2(3) upper 2e-5 point and their sum in chi2(3 S)'s central 1 - 2e-4: false
    failure < 3e-4 per scenario. Per Euler angle too (|z| < 4.5: 7e-6 each) unless pitch is near -90."""
    sc = SCENARIOS[name]
    d2 = np.array([d2_of(run) for run in runs(name)])
    assert np.all(d2 < stats.chi2.isf(P_SEED, 3)), d2
    lo, hi = chi2_bounds(3 * len(d2))
    assert lo < d2.sum() < hi, (d2, lo, hi)
    for run in runs(name):
        c, t = run.cam, run.cam_truth
        # the matrix is the one of its own Euler angles (a nadir camera included)
        np.testing.assert_allclose(M321([c["yaw_deg"], c["pitch_deg"], c["roll_deg"]]), c["M_cam_body"], atol=1e-9)
        angles = ("pitch",) if sc.singular else ("yaw", "pitch", "roll")
        for a in angles:
            z = wrap180(c[f"{a}_deg"] - t[f"{a}_deg"]) / c["sigma_deg"][a]
            assert abs(z) < 4.5, (run.seed, a, z)


@pytest.mark.parametrize("name", SCENARIOS)
def test_chi_square_has_2n_minus_3_dof_and_agrees_with_the_model(runs, name):
    """The statistic's bookkeeping exactly; and the chi2 summed over the seeds within chi2(sum dof)'s
    central 1 - 2e-4 (a covariance built with M_cam_body^T gives a variance factor ~3 at 60/-25/5)."""
    total, dof = 0.0, 0
    for run in runs(name):
        chi = run.cam["chi_square"]
        used = [p for p in run.cam["points"] if p["used"]]
        assert run.cam["n_used"] == len(used)
        assert chi["dof"] == 2 * len(used) - 3
        assert chi["chi2"] == pytest.approx(sum(p["normalised_residual"] ** 2 for p in used), rel=1e-9)
        assert chi["variance_factor"] == pytest.approx(chi["chi2"] / chi["dof"], rel=1e-12)
        assert chi["p_value"] == pytest.approx(stats.chi2.sf(chi["chi2"], chi["dof"]), rel=1e-9)
        assert all(p["normalised_residual"] is None for p in run.cam["points"] if not p["used"])
        total += chi["chi2"]
        dof += chi["dof"]
    lo, hi = chi2_bounds(dof)
    assert lo < total < hi, (total / dof, lo / dof, hi / dof)


@pytest.mark.parametrize("name", SCENARIOS)
def test_window_heading_is_the_true_heading(runs, name):
    """Each window's heading (after the declination) against truth + AHRS bias + declination error: a
    window mean has 0.05 / sqrt(401) = 0.0025 deg of noise, the tolerance is 6 times that. An arithmetic
    mean of headings crossing 0/360 gives ~180 deg; a flipped declination sign 2 x 4.2 deg."""
    sc = SCENARIOS[name]
    for run in runs(name):
        want = expected_heading(run, sc)
        got = np.array([a["heading_deg"] for a in run.result["acquisitions"]])
        assert np.all((got >= 0.0) & (got < 360.0))
        assert np.all(np.abs(wrap180(got - want)) < 0.015), (run.seed, got, want)


@pytest.mark.parametrize("name", SCENARIOS)
def test_declination_applied(runs, name):
    """deg, sigma and source of the declination, against pygeomag called here for "wmm" (sigma by WMM's
    formula, not a constant), the stated value otherwise, nothing with a true heading."""
    sc = SCENARIOS[name]
    for run in runs(name):
        decl = run.result["declination"]
        if sc.heading == "wmm":
            d, s = wmm(*SITE, iso=run.truth["acquisitions"][0]["start"])
            assert decl["deg"] == pytest.approx(d, abs=1e-3) and d > 4.0
            assert decl["sigma_deg"] == pytest.approx(s, rel=1e-4) and s > 0.3
            assert decl["source"].startswith("WMM2025")
        elif sc.heading == "true":
            assert decl["deg"] == 0.0 and decl["sigma_deg"] == 0.0
        else:
            assert decl["deg"] == run.truth["declination_stated_deg"]
            assert decl["sigma_deg"] == run.truth["noise_model"]["declination"]["sigma_deg"]
        budget = run.cam["error_budget_deg"]["declination"]
        assert (max(budget.values()) > 0.0) == (sc.heading != "true")


@pytest.mark.parametrize("name", SCENARIOS)
def test_target_centres_are_unbiased(runs, name):
    """Extracted centres against the true pixels of truth.json: the scatter is ~0.005 px here, so the mean
    over 60 points has ~0.0006 px of noise; 0.01 px (a tenth of the declared pixel sigma) is a bias."""
    err = []
    for run in runs(name):
        images = {a["id"]: a["images"][run.cam["id"]] for a in run.truth["acquisitions"]}
        err += [(p["u_px"] - images[p["acquisition"]]["u_px"], p["v_px"] - images[p["acquisition"]]["v_px"])
                for p in run.cam["points"]]
    err = np.array(err)
    assert np.all(np.abs(err.mean(axis=0)) < 0.01), err.mean(axis=0)
    assert np.all(np.abs(err) < 0.05), np.abs(err).max(axis=0)


# ------------------------------------------------------------------------------------------ teeth

def _patch(monkeypatch, targets: tuple[str, ...], make) -> None:
    """Replace every ``module:attr`` of ``targets`` that exists by ``make(original)`` (the pipeline binds
    some names at import); skip, saying so, if a refactor moved all of them."""
    done = 0
    for target in targets:
        module, attr = target.split(":")
        try:
            mod = importlib.import_module(module)
            original = getattr(mod, attr)
        except (ImportError, AttributeError):
            continue
        monkeypatch.setattr(mod, attr, make(original))
        done += 1
    if not done:
        pytest.skip(f"none of {targets} exists: point this mutation at the function's new home")


def _resolve(run: Run) -> dict:
    return result_dict(solve_session(run.folder))


def test_transposed_point_covariance_has_teeth(runs, monkeypatch):
    run = runs("side-60-25-5")[0]
    _patch(monkeypatch, ("boresight.estimate.error_model:point_covariances",),
           lambda f: lambda obs, M, *a, **k: f(obs, np.swapaxes(M, -1, -2), *a, **k))
    cam = _resolve(run)["cameras"][0]
    n_rejected = len(cam["points"]) - cam["n_used"]
    chi = cam["chi_square"]
    # the two statistics above, for this one session
    assert n_rejected > max_rejections(len(cam["points"])) or chi["chi2"] > chi2_bounds(chi["dof"])[1]


@pytest.mark.parametrize("mutant", ["sign", "constant sigma"])
def test_wmm_mutants_have_teeth(runs, monkeypatch, mutant):
    run = runs("side-85-wmm")[0]
    fake = {"sign": lambda d, s: (-d, s), "constant sigma": lambda d, s: (d, 0.26)}[mutant]
    _patch(monkeypatch, ("boresight.formats.session:wmm_declination_deg",),
           lambda f: lambda *a, **k: fake(*f(*a, **k)))
    try:
        r = _resolve(run)
    except (SolveError, InputError):
        return
    heading_ok = np.all(np.abs(wrap180(np.array([a["heading_deg"] for a in r["acquisitions"]])
                                       - expected_heading(run, SCENARIOS["side-85-wmm"]))) < 0.015)
    sigma_ok = r["declination"]["sigma_deg"] == pytest.approx(wmm(*SITE)[1], rel=1e-4)
    assert not (heading_ok and sigma_ok)


def test_centre_bias_has_teeth(runs, monkeypatch):
    run = runs("side-60-25-5")[0]

    def biased(f):
        def detect(*a, **k):
            det = f(*a, **k)
            return dataclasses.replace(det, u_px=det.u_px + 0.04) if det.ok else det
        return detect
    def biased_set(f):
        def find(*a, **k):
            cs = f(*a, **k)
            moved = [dataclasses.replace(c, u_px=c.u_px + 0.04) for c in cs.candidates]
            return dataclasses.replace(cs, candidates=type(cs.candidates)(moved))
        return find
    # the identification takes its pixels from the candidate search and, on a second look, from detect_target
    _patch(monkeypatch, ("boresight.estimate.identify:detect_target", "boresight.image.target:detect_target"), biased)
    _patch(monkeypatch, ("boresight.estimate.identify:find_candidates",
                         "boresight.image.candidates:find_candidates"), biased_set)
    cam = _resolve(run)["cameras"][0]
    images = {a["id"]: a["images"][cam["id"]] for a in run.truth["acquisitions"]}
    du = np.mean([p["u_px"] - images[p["acquisition"]]["u_px"] for p in cam["points"]])
    assert abs(du) >= 0.01


# ------------------------------------------------------------------------------------------ bugs found

def test_rear_looking_camera_session_is_valid(tmp_path):
    # was a bug: the simulator wrote nominal_ypr_deg = truth rounded to 1 deg without wrapping, so a camera at
    # yaw -179.7 got nominal yaw -180, which session.toml refuses ((-180, 360]); it now wraps into (-180, 180]
    pan = make_config("paper", camera_ids=("pan",)).cameras[0]
    truth = simulate_session(tmp_path / "s", preset="paper", seed=1, grid=GRID,
                             cameras=(dataclasses.replace(pan, ypr_deg=(-179.7, -5.0, 2.0)),))
    cam = result_dict(solve_session(tmp_path / "s"))["cameras"][0]
    t = truth["cameras"]["pan"]
    error = rotvec_deg(np.asarray(cam["M_cam_body"]) @ M321([t["yaw_deg"], t["pitch_deg"], t["roll_deg"]]).T)
    assert np.linalg.norm(error) < 1.0
