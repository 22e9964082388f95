"""Property-based tests (hypothesis).

* math: ECEF <-> geodetic <-> NED round trips, covariance rotation, GPST <-> UTC, .pos write/read;
  (the q-method against scipy lives in tests/test_solve.py);
* parsers: any bytes in a ``.pos``, ``acquisitions.csv``, ``ahrs.csv``, ``session.toml``, ``pixels.csv``
  or intrinsics YAML give either a parsed result or a one-line ``InputError`` — never another exception.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from boresight.errors import InputError
from boresight.formats.intrinsics import read_intrinsics, write_intrinsics
from boresight.formats.rtklib import read_pos, write_pos
from boresight.formats.session import load_session
from boresight.geometry import timescales
from boresight.geometry.camera import Intrinsics
from boresight.geometry.geodesy import (
    M_ned_ecef,
    ecef_to_geodetic,
    ecef_to_ned,
    enu_cov_to_ecef,
    geodetic_to_ecef,
)

FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

lat_deg = st.floats(-90, 90)
lon_deg = st.floats(-180, 180)
height_m = st.floats(-500, 20_000)

# ------------------------------------------------------------------------------------------ geodesy


@settings(max_examples=200, deadline=None)
@given(lat_deg, lon_deg, height_m)
def test_geodetic_ecef_geodetic_round_trip(lat, lon, h):
    xyz = geodetic_to_ecef(np.radians(lat), np.radians(lon), h)
    lat2, lon2, h2 = ecef_to_geodetic(xyz)
    # pyproj's inverse converges to a few micrometres (measured <= 6 um up to 20 km): 20 um, far below RTK's mm
    assert np.degrees(lat2) == pytest.approx(lat, abs=1e-9)
    assert h2 == pytest.approx(h, abs=2e-5)
    if abs(lat) < 89.999:  # longitude is undefined at the poles
        assert abs((np.degrees(lon2) - lon + 180) % 360 - 180) < 1e-9
    np.testing.assert_allclose(geodetic_to_ecef(lat2, lon2, h2), xyz, atol=2e-5)


@settings(max_examples=200, deadline=None)
@given(st.floats(-7e6, 7e6), st.floats(-7e6, 7e6), st.floats(-7e6, 7e6))
def test_ecef_geodetic_ecef_round_trip(x, y, z):
    r = np.hypot(np.hypot(x, y), z)
    if not 6.3e6 <= r <= 6.5e6:  # near the Earth's surface (pyproj's inverse is iterative elsewhere too)
        x, y, z = (np.array([x, y, z]) * 6.4e6 / max(r, 1.0)).tolist() if r > 1e3 else (6.4e6, 0.0, 0.0)
    xyz = np.array([x, y, z])
    np.testing.assert_allclose(geodetic_to_ecef(*ecef_to_geodetic(xyz)), xyz, atol=2e-5)


@settings(max_examples=200, deadline=None)
@given(lat_deg, lon_deg)
def test_ned_rotation_is_proper_and_matches_the_geodetic_directions(lat, lon):
    la, lo = np.radians(lat), np.radians(lon)
    M = M_ned_ecef(la, lo)
    np.testing.assert_allclose(M @ M.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(M) == pytest.approx(1.0, abs=1e-14)
    # down is along the ellipsoid normal: a point straight below, same lat/lon, is (0, 0, d) in NED
    p0 = geodetic_to_ecef(la, lo, 100.0)
    ned = ecef_to_ned(geodetic_to_ecef(la, lo, 100.0 - 37.5) - p0, la, lo)
    np.testing.assert_allclose(ned, [0.0, 0.0, 37.5], atol=1e-6)
    # north/east: a small step in latitude / longitude points along N / E
    if abs(lat) < 89.0:
        dn = ecef_to_ned(geodetic_to_ecef(la + 1e-7, lo, 100.0) - p0, la, lo)
        de = ecef_to_ned(geodetic_to_ecef(la, lo + 1e-7, 100.0) - p0, la, lo)
        assert dn[0] > 0 and abs(dn[1]) < 1e-6 * abs(dn[0]) + 1e-9 and abs(dn[2]) < 1e-3 * abs(dn[0])
        assert de[1] > 0 and abs(de[0]) < 1e-3 * abs(de[1]) + 1e-9 and abs(de[2]) < 1e-3 * abs(de[1])
    # ECEF -> NED -> ECEF
    v = np.array([3.0, -4.0, 12.0])
    np.testing.assert_allclose(M.T @ ecef_to_ned(v, la, lo), v, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(lat_deg, lon_deg, st.lists(st.floats(-1, 1), min_size=9, max_size=9))
def test_enu_covariance_rotation_keeps_eigenvalues(lat, lon, a):
    A = np.array(a).reshape(3, 3)
    C = A @ A.T + 1e-6 * np.eye(3)
    C2 = enu_cov_to_ecef(C, np.radians(lat), np.radians(lon))
    np.testing.assert_allclose(C2, C2.T, atol=1e-14)
    np.testing.assert_allclose(np.linalg.eigvalsh(C2), np.linalg.eigvalsh(C), atol=1e-12)


# ------------------------------------------------------------------------------------------ time


times_ns = st.integers(np.datetime64("1985-01-01", "ns").astype(np.int64),
                       np.datetime64("2100-01-01", "ns").astype(np.int64))


@settings(max_examples=200, deadline=None)
@given(times_ns)
def test_utc_gpst_round_trip(t):
    t = np.datetime64(t, "ns")
    g = timescales.utc_to_gpst(t)
    assert 0 <= (g - t) / np.timedelta64(1, "s") <= 18
    assert timescales.gpst_to_utc(g) == t
    assert timescales.to_gpst(timescales.from_gpst(g, "JST"), "JST") == g
    week, tow = timescales.datetime64_to_gps_week_tow(g)
    assert timescales.gps_week_tow_to_datetime64(week, tow) == g


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(lat=st.floats(-89.5, 89.5), lon=lon_deg, h=height_m, n=st.integers(1, 5),
       layout=st.sampled_from(["llh", "xyz"]), fmt=st.sampled_from(["date", "week"]),
       scale=st.sampled_from(["GPST", "UTC", "JST"]), sd=st.tuples(*[st.floats(0.0, 9.0)] * 3),
       rho=st.floats(-0.9, 0.9))
def test_pos_write_read_round_trip(tmp_path, lat, lon, h, n, layout, fmt, scale, sd, rho):
    t = np.datetime64("2026-06-15T08:00:00.000", "ns") + np.arange(n) * np.timedelta64(200, "ms")
    xyz = np.tile(geodetic_to_ecef(np.radians(lat), np.radians(lon), h), (n, 1)) + np.arange(n)[:, None] * 0.01
    # an anisotropic ENU covariance (sde, sdn, sdu and an EN correlation) rotated to ECEF by the textbook
    # East/North/Up rows written out here: swapped or rotated axes change it (a trace would not see them)
    la, lo = np.radians(lat), np.radians(lon)
    R = np.array([[-np.sin(lo), np.cos(lo), 0.0], [-np.sin(la) * np.cos(lo), -np.sin(la) * np.sin(lo), np.cos(la)],
                  [np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)]])
    e, nn, u = sd
    cov_enu = np.array([[e * e, rho * e * nn, 0.0], [rho * e * nn, nn * nn, 0.0], [0.0, 0.0, u * u]])
    cov = R.T @ cov_enu @ R
    write_pos(tmp_path / "x.pos", t, xyz, 1, 12, cov, layout=layout, time_format=fmt, time_scale=scale)
    sol = read_pos(tmp_path / "x.pos")
    assert (sol.epochs["time"].to_numpy() == t).all()
    tol = 2e-4 if layout == "llh" else 1e-4  # %14.9f deg (~0.1 mm) and %10.4f m
    np.testing.assert_allclose(sol.epochs[["x_m", "y_m", "z_m"]].to_numpy(), xyz, atol=tol)
    # the sd columns are printed %8.4f: |d(s^2)| <= 2 |s| 5e-5 + 2.5e-9 per element (|s| <= 9 m), at most 3x
    # that per element after the reader's rotation (Frobenius norm); the llh layout's ENU axes are those of
    # the epoch's own position (the 1 cm steps between epochs turn them by < 2e-9 rad)
    bound = 3 * (2 * max(sd) * 5e-5 + 2.5e-9) + 1e-9 * max(sd) ** 2
    np.testing.assert_allclose(sol.cov_ecef_m2, np.tile(cov, (n, 1, 1)), rtol=0, atol=bound)


# ------------------------------------------------------------------------------------------ parsers

_ALPHABET = list(b"0123456789,.-+:/eE TZ\"'=[]{}%#\n\r\t\x00\xffnaiQ") + [0xC3]


@st.composite
def mutations(draw, original: bytes):
    """A few byte-level edits of ``original``: replace, delete a run, insert, duplicate a line, truncate."""
    b = bytearray(original)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["replace", "delete", "insert", "dup_line", "truncate"]))
        k = draw(st.integers(0, max(0, len(b) - 1)))
        if kind == "replace" and b:
            b[k] = draw(st.sampled_from(_ALPHABET))
        elif kind == "delete":
            del b[k:k + draw(st.integers(1, 25))]
        elif kind == "insert":
            b[k:k] = bytes(draw(st.lists(st.sampled_from(_ALPHABET), min_size=1, max_size=8)))
        elif kind == "dup_line":
            start = b.rfind(b"\n", 0, k) + 1
            end = b.find(b"\n", k)
            end = len(b) if end < 0 else end + 1
            b[end:end] = b[start:end]
        else:
            b = b[:k]
    return bytes(b)


def _accepts_or_input_error(fn):
    try:
        fn()
    except InputError as e:
        assert "\n" not in str(e) and str(e).strip()


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The hand-built tiny session of tests/test_session.py (2 cameras, 3 acquisitions)."""
    from test_session import make_session
    return make_session(tmp_path_factory.mktemp("fuzz") / "tiny")


@pytest.fixture(scope="module")
def work(tiny, tmp_path_factory):
    """A copy to mutate in place (each example restores the file it changed)."""
    return shutil.copytree(tiny, tmp_path_factory.mktemp("fuzzwork") / "tiny")


def _fuzz_file(work, tiny, name, data):
    path = work / name
    path.write_bytes(data)
    try:
        _accepts_or_input_error(lambda: load_session(work))
    finally:
        shutil.copyfile(tiny / name, path)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["session.toml", "acquisitions.csv", "ahrs.csv", "pixels.csv", "gnss/target.pos",
                                  "gnss/ir.pos", "intrinsics/vis.yaml"])
def test_mutated_input_file_gives_a_session_or_an_input_error(tiny, work, name):
    original = (tiny / name).read_bytes()

    @FAST
    @given(mutations(original))
    def run(data):
        _fuzz_file(work, tiny, name, data)
    run()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["session.toml", "acquisitions.csv", "ahrs.csv", "pixels.csv", "gnss/target.pos"])
def test_arbitrary_bytes_give_an_input_error(tiny, work, name):
    @settings(max_examples=30, deadline=None)
    @given(st.binary(max_size=300))
    def run(data):
        _fuzz_file(work, tiny, name, data)
    run()


@pytest.mark.slow
def test_pos_reader_on_mutated_files(tmp_path):
    t = np.datetime64("2026-06-15T08:00:00", "ns") + np.arange(4) * np.timedelta64(1, "s")
    xyz = np.tile(geodetic_to_ecef(np.radians(41.1), np.radians(14.2), 70.0), (4, 1))
    for layout, fmt in (("llh", "date"), ("xyz", "week")):
        write_pos(tmp_path / f"{layout}.pos", t, xyz, [1, 2, 1, 5], 12, np.eye(3) * 1e-4, layout=layout,
                  time_format=fmt, time_scale="UTC")
        original = (tmp_path / f"{layout}.pos").read_bytes()
        path = tmp_path / f"fuzz-{layout}.pos"

        @settings(max_examples=150, deadline=None)
        @given(mutations(original))
        def run(data):
            path.write_bytes(data)
            _accepts_or_input_error(lambda: read_pos(path))
        run()


@pytest.mark.slow
def test_intrinsics_reader_on_mutated_and_arbitrary_bytes(tmp_path):
    K = np.array([[1316.0, 0.0, 642.7], [0.0, 1317.0, 477.4], [0.0, 0.0, 1.0]])
    write_intrinsics(tmp_path / "cam.yaml", Intrinsics(1280, 960, K, np.array([-0.32, 0.62, 2e-4, -1.5e-4, 0.0])))
    original = (tmp_path / "cam.yaml").read_bytes()
    path = tmp_path / "fuzz.yaml"

    @settings(max_examples=150, deadline=None)
    @given(st.one_of(mutations(original), st.binary(max_size=200),
                     st.text(max_size=200).map(lambda s: ("%YAML:1.0\n---\n" + s).encode())))
    def run(data):
        path.write_bytes(data)
        _accepts_or_input_error(lambda: read_intrinsics(path))
    run()
