"""RTKLIB .pos reader/writer against the real samples' text and independent conversions."""

import math
import os
import signal
from pathlib import Path

import numpy as np
import pandas as pd
import pymap3d
import pytest

from boresight.errors import InputError
from boresight.formats import rtklib
from boresight.formats.rtklib import read_pos, write_pos
from boresight.geometry import timescales

DATA = Path(__file__).parent / "data" / "rtklib"
DEMO5 = DATA / "demo5_b34f_f.head400.pos"
WEEK = DATA / "py_0315f.head200.pos"


def rows(path):
    """(line number, fields) of the solution rows, by a plain text scan."""
    return [(i, t.split()) for i, t in enumerate(path.read_text().splitlines(), 1) if t and not t.startswith("%")]


def M_enu_ecef(lat_deg, lon_deg):
    la, lo = np.radians(lat_deg), np.radians(lon_deg)
    return np.array([[-np.sin(lo), np.cos(lo), 0],
                     [-np.sin(la) * np.cos(lo), -np.sin(la) * np.sin(lo), np.cos(la)],
                     [np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)]])


def test_demo5_llh_sample():
    sol = read_pos(DEMO5)
    ep = sol.epochs
    assert sol.layout == "llh" and sol.time_scale == "GPST"
    assert sol.header[0] == "% program   : RTKPOST ver.demo5 b34f" and len(sol.header) == 24
    assert len(ep) == len(rows(DEMO5)) == 376
    # first fixed epoch, from the file text (line 93)
    fix = ep[ep.Q == 1].iloc[0]
    assert fix.line == 93
    assert fix.time == np.datetime64("2020-12-24T21:29:50")
    assert fix.lat_deg == 40.097023811 and fix.lon_deg == -105.147249852 and fix.h_m == 1578.1210
    assert fix.ratio == 3.0 and fix.ns == 11
    assert (ep.Q == 1).sum() == sum(1 for _, f in rows(DEMO5) if f[5] == "1")
    # ECEF against pymap3d
    x, y, z = pymap3d.geodetic2ecef(ep.lat_deg.values, ep.lon_deg.values, ep.h_m.values)
    np.testing.assert_allclose(ep[["x_m", "y_m", "z_m"]].values, np.stack([x, y, z], 1), atol=1e-6)
    # covariance: first row sdn 1.4193 sde 1.3913 sdu 2.9108 sdne -0.4639 sdeu 0.9795 sdun -1.1219
    M = M_enu_ecef(ep.lat_deg[0], ep.lon_deg[0])
    c = M @ sol.cov_ecef_m2[0] @ M.T
    np.testing.assert_allclose(np.diag(c), [1.3913**2, 1.4193**2, 2.9108**2], rtol=1e-12)
    np.testing.assert_allclose([c[0, 1], c[0, 2], c[1, 2]], [-0.4639**2, 0.9795**2, -1.1219**2], rtol=1e-12)
    np.testing.assert_allclose(sol.cov_ecef_m2, np.swapaxes(sol.cov_ecef_m2, 1, 2))


def test_week_tow_sample():
    sol = read_pos(WEEK)
    ep = sol.epochs
    assert len(sol.header) == 1 and len(ep) == 199
    # 2137 422922.000 = 2020-12-24 21:28:42 GPST (demo5 header of the same data set)
    assert ep.time[0] == np.datetime64("2020-12-24T21:28:42")
    assert ep.time.iloc[-1] == np.datetime64("2020-12-24T21:32:00")  # tow 423120
    assert ep.line[0] == 2 and ep.age_s[0] == 28.01 and ep.sde_m[0] == 7.1280 and ep.sdeu_m[0] == -2.9836
    assert set(ep.Q) == {2}


XYZ_TEXT = """\
% program   : RTKPOST ver.2.4.3 b34
% (x/y/z-ecef=WGS84,Q=1:fix,2:float,3:sbas,4:dgps,5:single,6:ppp,ns=# of satellites)
%  UTC                       x-ecef(m)      y-ecef(m)      z-ecef(m)   Q  ns   sdx(m)   sdy(m)   sdz(m)  sdxy(m)  sdyz(m)  sdzx(m) age(s)  ratio
2020/12/24 21:28:24.000  -1276971.5587  -4717197.3421   4087249.4158   1  11   0.0100   0.0200   0.0300  -0.0050   0.0060  -0.0070   1.00  999.9
2020/12/24 21:28:24.200  -1276971.5600  -4717197.3400   4087249.4100   2   9   0.1000   0.2000   0.3000   0.0500  -0.0600   0.0700   1.20    2.5
"""


def test_xyz_utc_layout(tmp_path):
    p = tmp_path / "x.pos"
    p.write_text(XYZ_TEXT)
    sol = read_pos(p)
    ep = sol.epochs
    assert sol.layout == "xyz" and sol.time_scale == "UTC"
    # UTC + 18 s in 2020
    assert ep.time[0] == np.datetime64("2020-12-24T21:28:42") and ep.time[1] == np.datetime64("2020-12-24T21:28:42.2")
    assert ep.x_m[0] == -1276971.5587 and list(ep.Q) == [1, 2] and list(ep.ns) == [11, 9] and ep.ratio[0] == 999.9
    np.testing.assert_allclose(sol.cov_ecef_m2[0], [[1e-4, -25e-6, -49e-6], [-25e-6, 4e-4, 36e-6],
                                                    [-49e-6, 36e-6, 9e-4]], rtol=1e-12)
    lat, lon, h = pymap3d.ecef2geodetic(-1276971.5587, -4717197.3421, 4087249.4158)
    assert abs(ep.lat_deg[0] - lat) < 1e-10 and abs(ep.lon_deg[0] - lon) < 1e-10 and abs(ep.h_m[0] - h) < 1e-5


@pytest.mark.parametrize("layout", ["llh", "xyz"])
@pytest.mark.parametrize("time_format", ["date", "week"])
@pytest.mark.parametrize("time_scale", ["GPST", "UTC"])
def test_write_read_round_trip(tmp_path, layout, time_format, time_scale):
    rng = np.random.default_rng(1)
    n = 20
    t = np.datetime64("2016-12-31T23:59:30", "ns") + (np.arange(n) * 200_000_000 + 1).astype("timedelta64[ns]")
    t = t.astype("datetime64[ms]").astype("datetime64[ns]")  # the file holds milliseconds
    lat, lon = np.radians(rng.uniform(-80, 80, n)), np.radians(rng.uniform(-180, 180, n))
    x, y, z = pymap3d.geodetic2ecef(lat, lon, rng.uniform(-100, 3000, n), deg=False)
    ecef = np.stack([x, y, z], 1)
    A = rng.normal(scale=0.05, size=(n, 3, 3))
    cov = A @ np.swapaxes(A, 1, 2)
    Q = rng.integers(1, 7, n)
    ns = rng.integers(4, 30, n)
    age, ratio = rng.uniform(0, 30, n), rng.uniform(0, 999, n)
    p = tmp_path / "s.pos"
    write_pos(p, t, ecef, Q, ns, cov, layout=layout, time_format=time_format, time_scale=time_scale,
              age_s=age, ratio=ratio)
    sol = read_pos(p)
    ep = sol.epochs
    assert sol.layout == layout and sol.time_scale == time_scale
    np.testing.assert_array_equal(ep.time.values, t)
    np.testing.assert_allclose(ep[["x_m", "y_m", "z_m"]].values, ecef, atol=2e-4)
    np.testing.assert_array_equal(ep.Q, Q)
    np.testing.assert_array_equal(ep.ns, ns)
    np.testing.assert_allclose(ep.age_s, age, atol=0.006)
    np.testing.assert_allclose(ep.ratio, ratio, atol=0.06)
    # sd printed to 0.1 mm: covariance error <= 2 |s| 5e-5 + (5e-5)^2
    s_max = np.sqrt(np.abs(cov)).max()
    np.testing.assert_allclose(sol.cov_ecef_m2, cov, atol=2 * s_max * 5e-5 + 3e-9)
    # the text looks like RTKPOST's: header line, fixed columns
    text = p.read_text().splitlines()
    assert text[0] == "% program   : boresight simulate"
    first = next(line for line in text if not line.startswith("%"))
    if layout == "llh":
        assert f"{np.degrees(lat[0]):14.9f}" in first


BAD = [
    ("2020/12/24 21:29:57.000   40.097023811 -105.147249852  1578.1210   7  11   0.0061   0.0059   0.0135"
     "  -0.0020   0.0040  -0.0048   0.00    3.0", "Q"),
    ("2020/12/24 21:29:57.000   40.097023811 -105.147249852  1578.1210   1  11  -0.0061   0.0059   0.0135"
     "  -0.0020   0.0040  -0.0048   0.00    3.0", "sdn(m)"),
    ("2020/12/24 21:29:57.000   90.097023811 -105.147249852  1578.1210   1  11   0.0061   0.0059   0.0135"
     "  -0.0020   0.0040  -0.0048   0.00    3.0", "latitude(deg)"),
    ("2020/12/24 21:29:57.000   40.097023811 -105.147249852  nan   1  11   0.0061   0.0059   0.0135"
     "  -0.0020   0.0040  -0.0048   0.00    3.0", "height(m)"),
    ("2020/13/24 21:29:57.000   40.097023811 -105.147249852  1578.1210   1  11   0.0061   0.0059   0.0135"
     "  -0.0020   0.0040  -0.0048   0.00    3.0", "time"),
    ("2020/12/24 21:28:45.000   40.097023811 -105.147249852  1578.1210   1  11   0.0061   0.0059   0.0135"
     "  -0.0020   0.0040  -0.0048   0.00    3.0", "time"),   # goes back in time
    ("2020/12/24 21:29:57.000   40.097023811 -105.147249852  1578.1210   1  11", None),
]


@pytest.mark.parametrize("bad,field", BAD)
def test_bad_row_names_file_line_field(tmp_path, bad, field):
    lines = DEMO5.read_text().splitlines()
    lines[99] = bad  # line 100
    p = tmp_path / "bad.pos"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as e:
        read_pos(p)
    assert e.value.line == 100 and e.value.file == str(p)
    assert e.value.field == field
    assert str(e.value).startswith(f"{p}:100: ")


def test_header_problems(tmp_path):
    lines = DEMO5.read_text().splitlines()
    p = tmp_path / "h.pos"
    p.write_text("\n".join(lines[:23] + lines[24:]) + "\n")
    with pytest.raises(InputError, match="column-header"):
        read_pos(p)
    swapped = lines[23].replace("sdn(m)", "sdX(m)")
    p.write_text("\n".join(lines[:23] + [swapped] + lines[24:]) + "\n")
    with pytest.raises(InputError, match="sdn") as e:
        read_pos(p)
    assert e.value.line == 24
    p.write_text("\n".join(lines[:24]) + "\n")
    with pytest.raises(InputError, match="no solution epochs"):
        read_pos(p)
    with pytest.raises(InputError, match="not found"):
        read_pos(tmp_path / "missing.pos")


def test_columns_found_by_name(tmp_path):
    # a reordered header is followed (columns are located by name), so a swap is not silently misread
    lines = DEMO5.read_text().splitlines()
    head = lines[23].replace("age(s)", "TMP").replace("ratio", "age(s)").replace("TMP", "ratio")
    p = tmp_path / "r.pos"
    p.write_text("\n".join(lines[:23] + [head] + lines[24:]) + "\n")
    ep = read_pos(p).epochs
    assert ep.age_s[ep.line == 93].item() == 3.0 and ep.ratio[ep.line == 93].item() == 0.0


def test_fuzz_garbled_lines_give_input_error_or_result(tmp_path):
    rng = np.random.default_rng(7)
    lines = DEMO5.read_text().splitlines()
    alphabet = np.array(list(b"0123456789 .-+/:eE%naQ\t\x00\xff"), dtype=np.uint8)
    p = tmp_path / "f.pos"
    for trial in range(150):
        new = [line.encode() for line in lines[:60]]
        for _ in range(rng.integers(1, 4)):
            k = int(rng.integers(0, len(new)))
            kind = rng.integers(0, 4)
            if kind == 0:
                new[k] = bytes(rng.choice(alphabet, rng.integers(0, 150)))
            elif kind == 1:
                new[k] = new[k][: rng.integers(0, len(new[k]) + 1)]
            elif kind == 2 and new[k]:
                b = bytearray(new[k])
                b[rng.integers(0, len(b))] = int(rng.choice(alphabet))
                new[k] = bytes(b)
            else:
                new[k] = bytes(rng.integers(0, 256, rng.integers(0, 80), dtype=np.uint8))
        p.write_bytes(b"\n".join(new))
        try:
            read_pos(p)
        except InputError as e:
            assert "\n" not in str(e) and str(p) in str(e)


# ------------------------------------------------------------------------ hostile and edge-case input

LLH_NAMES = "latitude(deg) longitude(deg)  height(m)   Q  ns   sdn(m)   sde(m)   sdu(m)  sdne(m)  sdeu(m)  sdun(m)"
XYZ_NAMES = "x-ecef(m)      y-ecef(m)      z-ecef(m)   Q  ns   sdx(m)   sdy(m)   sdz(m)  sdxy(m)  sdyz(m)  sdzx(m)"
SD_GOOD = (0.0061, 0.0059, 0.0135, -0.0020, 0.0040, -0.0048)


def row(t="2020/12/24 21:29:50.000", pos=(40.097023811, -105.147249852, 1578.1210), Q=1, ns=11, sd=SD_GOOD,
        age=0.0, ratio=3.0, layout="llh"):
    p = " ".join(f"{v:14.9f}" if layout == "llh" and k < 2 else f"{v:14.4f}" for k, v in enumerate(pos))
    s = " ".join(f"{v:8.4f}" for v in sd)
    return f"{t} {p} {Q:3} {ns:3} {s} {age:6.2f} {ratio:6.1f}"


XYZ_POS = (-1276971.5587, -4717197.3421, 4087249.4158)


def pos_file(tmp_path, rows, layout="llh", scale="GPST", name="t.pos") -> Path:
    names = LLH_NAMES if layout == "llh" else XYZ_NAMES
    p = tmp_path / name
    p.write_text(f"% program   : test\n%  {scale:<20} {names} age(s)  ratio\n" + "\n".join(rows) + "\n")
    return p


def refused(path, line, field, *words):
    with pytest.raises(InputError) as e:
        read_pos(path)
    msg = str(e.value)
    assert e.value.line == line and e.value.field == field, msg
    assert "\n" not in msg and msg.startswith(f"{path}:{line}: {field}: "), msg
    for w in words:
        assert w in msg, msg
    return msg


# llh: sdne pairs (n, e), sdeu (e, u), sdun (u, n); xyz: sdxy, sdyz, sdzx
@pytest.mark.parametrize("layout,k,field", [("llh", 3, "sdne(m)"), ("llh", 4, "sdeu(m)"), ("llh", 5, "sdun(m)"),
                                            ("xyz", 3, "sdxy(m)"), ("xyz", 4, "sdyz(m)"), ("xyz", 5, "sdzx(m)")])
@pytest.mark.parametrize("sign", [1, -1])
def test_a_correlation_above_one_is_not_a_covariance(tmp_path, layout, k, field, sign):
    diag = (0.0100, 0.0200, 0.0300)
    i, j = {3: (0, 1), 4: (1, 2), 5: (2, 0)}[k]
    s = sign * 1.2 * math.sqrt(diag[i] * diag[j])  # correlation 1.44
    sd = list(diag) + [0.0, 0.0, 0.0]
    sd[k] = round(s, 4)
    pos = XYZ_POS if layout == "xyz" else (40.0, -105.0, 1500.0)
    rows = [row(pos=pos, sd=diag + (0, 0, 0), layout=layout),
            row(t="2020/12/24 21:29:51.000", pos=pos, sd=sd, layout=layout)]
    p = pos_file(tmp_path, rows, layout)
    rho = sd[k] ** 2 / (diag[i] * diag[j])
    assert rho > 1.4
    refused(p, 4, field, "not a covariance", f"{rho:.3g}")


@pytest.mark.parametrize("layout", ["llh", "xyz"])
def test_each_correlation_below_one_but_not_positive_definite(tmp_path, layout):
    # unit sd, correlations +0.9025, +0.9025, -0.9025: every 2x2 minor is positive, the determinant is not
    s = 0.0095
    sd = (0.0100, 0.0100, 0.0100, s, s, -s)
    C = 1e-4 * np.array([[1, .9025, -.9025], [.9025, 1, .9025], [-.9025, .9025, 1]])
    assert all(abs(C[a, b]) < 1e-4 for a, b in ((0, 1), (1, 2), (0, 2))) and np.linalg.det(C) < 0
    pos = XYZ_POS if layout == "xyz" else (40.0, -105.0, 1500.0)
    p = pos_file(tmp_path, [row(pos=pos, sd=sd, layout=layout)], layout)
    names = ("sdne(m)/sdeu(m)/sdun(m)" if layout == "llh" else "sdxy(m)/sdyz(m)/sdzx(m)")
    refused(p, 3, names, "negative eigenvalue")


@pytest.mark.parametrize("sd,ok", [
    ((0.0100, 0.0100, 0.0100, 0.0100, 0.0100, 0.0100), True),     # correlation exactly 1: singular, valid
    ((0.0003, 0.0003, 0.0010, 0.0004, 0.0000, 0.0000), True),     # 0.4^2 > 0.3*0.3, but 0.35^2 <= 0.35^2
    ((0.0003, 0.0003, 0.0010, 0.0005, 0.0000, 0.0000), False),    # no rounding of the digits explains it
    ((0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.0000), True),
])
def test_rounding_of_the_printed_digits_is_allowed_for(tmp_path, sd, ok):
    p = pos_file(tmp_path, [row(sd=sd)])
    if ok:
        assert len(read_pos(p).epochs) == 1
    else:
        refused(p, 3, "sdne(m)", "correlation")


def test_nearly_singular_covariances_written_to_01_mm_are_accepted(tmp_path):
    # fully correlated axes (rank 1) and rank 2, as RTKLIB prints them: rounding must not make them fail
    rng = np.random.default_rng(2)
    rows = []
    for k in range(200):
        a = rng.normal(scale=rng.choice([1e-3, 1e-2, 1.0]), size=(3, rng.integers(1, 3)))
        C = a @ a.T
        s = [math.sqrt(C[0, 0]), math.sqrt(C[1, 1]), math.sqrt(C[2, 2])]
        s += [math.copysign(math.sqrt(abs(C[a_, b_])), C[a_, b_]) for a_, b_ in ((0, 1), (1, 2), (2, 0))]
        rows.append(row(t=f"2020/12/24 21:{k // 60:02d}:{k % 60:02d}.000", sd=[round(v, 4) for v in s]))
    assert len(read_pos(pos_file(tmp_path, rows)).epochs) == 200


BOUNDS = [  # (column index in row(), value, field, accepted)
    ("lat", 90.0, "latitude(deg)", True), ("lat", -90.0, "latitude(deg)", True),
    ("lat", 90.000000001, "latitude(deg)", False), ("lon", -180.0, "longitude(deg)", True),
    ("lon", -180.000000001, "longitude(deg)", False), ("lon", 359.999999999, "longitude(deg)", True),
    ("lon", 360.0, "longitude(deg)", False), ("h", -1000.0, "height(m)", True), ("h", -1000.0001, "height(m)", False),
    ("h", 100000.0, "height(m)", True), ("h", 100000.0001, "height(m)", False),
    ("Q", 0, "Q", False), ("Q", 6, "Q", True), ("Q", 7, "Q", False), ("Q", "1.5", "Q", False),
    ("ns", 0, "ns", True), ("ns", 255, "ns", True), ("ns", 256, "ns", False), ("ns", "2.5", "ns", False),
    ("sdn", 999.9999, "sdn(m)", True), ("sdn", 1000.0, "sdn(m)", False), ("sdu", -0.0001, "sdu(m)", False),
    ("age", -0.01, "age(s)", False), ("ratio", -0.1, "ratio", False), ("ratio", 999.9, "ratio", True),
    ("h", "1e999", "height(m)", False), ("sde", "1e999", "sde(m)", False),
]


@pytest.mark.parametrize("what,value,field,ok", BOUNDS)
def test_every_column_is_bounded(tmp_path, what, value, field, ok):
    lat, lon, h = 40.0, -105.0, 1500.0
    tokens = row(pos=(lat, lon, h), sd=(0.01, 0.01, 0.01, 0, 0, 0)).split()
    at = {"lat": 2, "lon": 3, "h": 4, "Q": 5, "ns": 6, "sdn": 7, "sde": 8, "sdu": 9, "age": 13, "ratio": 14}[what]
    tokens[at] = str(value)
    p = pos_file(tmp_path, [" ".join(tokens)])
    if ok:
        ep = read_pos(p).epochs
        if what == "lon":  # 0..360 east is the same meridian as -180..180
            x, y, z = pymap3d.geodetic2ecef(lat, float(value), h)
            np.testing.assert_allclose(ep[["x_m", "y_m", "z_m"]].values[0], [x, y, z], atol=1e-6)
            assert -180 <= ep.lon_deg[0] < 180
    else:
        refused(p, 3, field)


@pytest.mark.parametrize("h,ok", [(99_000.0, True), (200_000.0, False), (-2000.0, False)])
def test_xyz_height_is_bounded_too(tmp_path, h, ok):
    x, y, z = pymap3d.geodetic2ecef(40.0, -105.0, h)
    p = pos_file(tmp_path, [row(pos=(x, y, z), sd=(0.01, 0.01, 0.01, 0, 0, 0), layout="xyz")], "xyz")
    if ok:
        assert read_pos(p).epochs.h_m[0] == pytest.approx(h, abs=1e-3)
    else:
        refused(p, 3, "x-ecef(m)", "above the ellipsoid", "[-1000, 100000]")


LEAP_ROWS = [("2016/12/31 23:59:59.000", 16.0), ("2016/12/31 23:59:59.500", 16.5),
             ("2016/12/31 23:59:60.000", 17.0), ("2016/12/31 23:59:60.500", 17.5),
             ("2017/01/01 00:00:00.000", 18.0), ("2017/01/01 00:00:00.500", 18.5)]


@pytest.mark.parametrize("layout", ["llh", "xyz"])
def test_utc_file_across_the_2016_leap_second(tmp_path, layout):
    # Bulletin C: GPS-UTC 17 s in 2016, 18 s from 2017-01-01; GPS week 1930 began 2017-01-01 00:00 GPST
    pos = XYZ_POS if layout == "xyz" else (40.0, -105.0, 1500.0)
    p = pos_file(tmp_path, [row(t=t, pos=pos, layout=layout) for t, _ in LEAP_ROWS], layout, "UTC")
    week, tow = timescales.datetime64_to_gps_week_tow(read_pos(p).epochs.time.to_numpy())
    assert list(week) == [1930] * 6
    np.testing.assert_allclose(tow, [s for _, s in LEAP_ROWS], atol=1e-9)


def test_jst_leap_second_is_at_0859(tmp_path):
    rows = [row(t=t) for t in ("2017/01/01 08:59:59.500", "2017/01/01 08:59:60.500", "2017/01/01 09:00:00.500")]
    week, tow = timescales.datetime64_to_gps_week_tow(read_pos(pos_file(tmp_path, rows, scale="JST")).epochs.time)
    np.testing.assert_allclose(tow, [16.5, 17.5, 18.5], atol=1e-9)
    assert list(week) == [1930] * 3


@pytest.mark.parametrize("t,scale,words", [
    ("2016/12/30 23:59:60.000", "UTC", "not followed by a leap second"),
    ("2017/06/30 23:59:60.000", "UTC", "not followed by a leap second"),
    ("2016/12/31 23:59:60.000", "GPST", "GPST has no leap seconds"),
    ("2016/12/31 23:59:60.000", "JST", "not followed by a leap second"),
    ("2016/12/31 23:59:61.000", "UTC", "[0, 61)"),
    ("2017/02/29 12:00:00.000", "UTC", "day outside the month"),
])
def test_second_60_elsewhere_is_an_error(tmp_path, t, scale, words):
    p = pos_file(tmp_path, [row(t="2016/12/30 00:00:00.000"), row(t=t)], scale=scale)
    refused(p, 4, "time", f"is not a valid {scale} time", words)


def test_write_pos_writes_the_leap_second_as_second_60_and_reads_it_back(tmp_path):
    t = np.datetime64("2017-01-01T00:00:15.5", "ns") + np.arange(8) * np.timedelta64(500, "ms")
    xyz = np.tile(XYZ_POS, (8, 1))
    for scale, stamp in (("UTC", "2016/12/31 23:59:60.500"), ("JST", "2017/01/01 08:59:60.500")):
        write_pos(tmp_path / "w.pos", t, xyz, 1, 10, np.eye(3) * 1e-4, time_scale=scale, layout="xyz")
        assert stamp in (tmp_path / "w.pos").read_text()
        np.testing.assert_array_equal(read_pos(tmp_path / "w.pos").epochs.time.to_numpy(), t)


def test_rtklibs_repeated_second_after_a_leap_second_is_explained(tmp_path):
    # RTKLIB's gpst2utc writes GPST 00:00:17.0/17.5 (the leap second) as UTC 00:00:00.0/00:00:00.5,
    # then GPST 00:00:18.0 as 00:00:00.0 again
    rows = [row(t=t) for t in ("2016/12/31 23:59:59.500", "2017/01/01 00:00:00.000", "2017/01/01 00:00:00.500",
                               "2017/01/01 00:00:00.000")]
    refused(pos_file(tmp_path, rows, scale="UTC"), 6, "time", "duplicate", "leap second", "GPST")


@pytest.mark.parametrize("encoding,bom,words", [
    ("utf-16", b"", "UTF-16 little-endian, byte-order mark FF FE"),
    ("utf-16-be", b"\xfe\xff", "UTF-16 big-endian, byte-order mark FE FF"),
    ("utf-16-le", b"", "UTF-16 little-endian, no byte-order mark"),
    ("utf-32", b"", "UTF-32 little-endian"),
])
def test_utf16_is_named_not_reported_as_a_missing_header(tmp_path, encoding, bom, words):
    p = tmp_path / "ps.pos"
    p.write_bytes(bom + WEEK.read_text().encode(encoding))
    with pytest.raises(InputError) as e:
        read_pos(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}: not UTF-8 text: it is {words}"), msg
    assert "UTF-8" in msg and "column-header" not in msg


def test_utf8_bom_and_crlf_are_accepted(tmp_path):
    # the week sample has its column header on line 1, right after where the BOM goes
    p = tmp_path / "bom.pos"
    p.write_bytes(b"\xef\xbb\xbf" + WEEK.read_bytes().replace(b"\n", b"\r\n"))
    a, b = read_pos(p).epochs, read_pos(WEEK).epochs
    pd.testing.assert_frame_equal(a, b)


def test_non_regular_files_are_refused_without_blocking(tmp_path):
    with pytest.raises(InputError, match="is a folder, not a regular RTKLIB .pos file"):
        read_pos(tmp_path)
    if os.path.exists("/dev/null"):
        with pytest.raises(InputError, match="character device"):
            read_pos("/dev/null")
    if hasattr(os, "mkfifo"):
        fifo = tmp_path / "fifo.pos"
        os.mkfifo(fifo)

        def hang(*_):
            raise AssertionError("read_pos blocked on a FIFO")
        old = signal.signal(signal.SIGALRM, hang)
        signal.alarm(5)
        try:
            with pytest.raises(InputError, match="FIFO"):
                read_pos(fifo)
        finally:
            signal.alarm(0)
            signal.signal(signal.SIGALRM, old)


def test_size_limit(tmp_path, monkeypatch):
    big = tmp_path / "big.pos"
    with open(big, "wb") as f:
        f.truncate(rtklib.MAX_POS_BYTES + 1)  # sparse: refused from its size, never read
    with pytest.raises(InputError, match="200 MB limit"):
        read_pos(big)
    monkeypatch.setattr(rtklib, "MAX_POS_BYTES", WEEK.stat().st_size)
    assert len(read_pos(WEEK).epochs) == 199
    monkeypatch.setattr(rtklib, "MAX_POS_BYTES", WEEK.stat().st_size - 1)
    with pytest.raises(InputError, match="limit"):
        read_pos(WEEK)


def test_code_page_bytes_in_a_comment_are_tolerated_but_nul_bytes_are_not(tmp_path):
    # RTKPOST on Windows writes input paths in the system code page (here latin-1 'é')
    p = tmp_path / "cp.pos"
    p.write_bytes(b"% inp file  : C:\\donn\xe9es\\rover.obs\n" + WEEK.read_bytes())
    pd.testing.assert_frame_equal(read_pos(p).epochs.drop(columns="line"), read_pos(WEEK).epochs.drop(columns="line"))
    data = bytearray(WEEK.read_bytes())
    at = data.index(b"\n", data.index(b"\n") + 1) + 5  # on line 3
    data[at] = 0
    p.write_bytes(bytes(data))
    with pytest.raises(InputError) as e:
        read_pos(p)
    assert e.value.line == 3 and f"not UTF-8 text: NUL byte at byte {at}" in str(e.value)
