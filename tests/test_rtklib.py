"""RTKLIB .pos reader/writer against the real samples' text and independent conversions."""

from pathlib import Path

import numpy as np
import pymap3d
import pytest

from boresight.errors import InputError
from boresight.formats.rtklib import read_pos, write_pos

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
