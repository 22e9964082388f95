"""NMEA 0183 reader: RTKLIB .pos -> NMEA (GGA + GST + ZDA written here, checksums by hand) -> read_nmea
agrees with read_pos of the same data; dates, midnight rollover, rejected qualities, checksums, precision."""

import inspect
import shutil
import warnings
from functools import reduce

import numpy as np
import pytest

import boresight.formats.session
from boresight.errors import InputError
from boresight.formats.gnss import read_gnss
from boresight.formats.nmea import NmeaPrecisionWarning, NmeaSolution, read_nmea
from boresight.formats.rtklib import read_pos
from boresight.geometry.timescales import gpst_to_utc
from boresight.simulate import simulate_session

SEP_M = 46.9  # geoid separation written in every GGA (any value: h = alt + sep)


def checksum(body: str) -> str:
    """XOR of the bytes between '$' and '*' (NMEA 0183), computed here independently of pynmeagps."""
    return f"{reduce(lambda a, b: a ^ b, body.encode(), 0):02X}"


def sentence(body: str) -> str:
    return f"${body}*{checksum(body)}"


def dmm(value_deg: float, decimals: int, degree_digits: int, hemis: str) -> tuple[str, str]:
    """Signed degrees -> ('ddmm.mmmm', hemisphere), rounded once in integer units of the last decimal."""
    units = round(abs(value_deg) * 60 * 10 ** decimals)
    deg, rem = divmod(units, 60 * 10 ** decimals)
    minutes = f"{rem // 10 ** decimals:02d}.{rem % 10 ** decimals:0{decimals}d}"
    return f"{deg:0{degree_digits}d}{minutes}", hemis[0] if value_deg >= 0 else hemis[1]


def hhmmss(t_utc) -> tuple[str, str]:
    """datetime64 UTC -> ('hhmmss.ss', 'dd,mm,yyyy')."""
    s = str(np.datetime64(t_utc, "ms"))
    day, clock = s.split("T")
    y, mo, d = day.split("-")
    hh, mm, rest = clock.split(":")
    ss = float(rest)
    assert round(ss, 2) == ss, "epochs on a 10 ms grid"
    return f"{hh}{mm}{ss:05.2f}", f"{d},{mo},{y}"


def pos_to_nmea(pos_path, out_path, *, decimals=8, talkers=("GN",), quality=None, zda_every=1):
    """Write the epochs of an RTKLIB .pos as GGA + GST (+ ZDA every ``zda_every`` epochs)."""
    sol = read_pos(pos_path)
    e = sol.epochs
    lines = []
    for k, row in enumerate(e.itertuples(index=False)):
        tk = talkers[k % len(talkers)]
        clock, date = hhmmss(gpst_to_utc(np.datetime64(row.time, "ns")))
        lat, ns_ = dmm(row.lat_deg, decimals, 2, "NS")
        lon, ew = dmm(row.lon_deg, decimals, 3, "EW")
        q = (4 if row.Q == 1 else 5) if quality is None else quality
        alt = row.h_m - SEP_M
        lines.append(sentence(f"{tk}GGA,{clock},{lat},{ns_},{lon},{ew},{q},{row.ns:02d},0.8,{alt:.4f},M,"
                              f"{SEP_M:.4f},M,1.0,0000"))
        lines.append(sentence(f"{tk}GST,{clock},0.5,{max(row.sdn_m, row.sde_m):.4f},{min(row.sdn_m, row.sde_m):.4f},"
                              f"0.0,{row.sdn_m:.4f},{row.sde_m:.4f},{row.sdu_m:.4f}"))
        if k % zda_every == 0:
            lines.append(sentence(f"{tk}ZDA,{clock},{date},00,00"))
        lines.append(sentence(f"{tk}GSV,1,1,01,05,40,180,45"))  # not used: checked and skipped
    out_path.write_text("\r\n".join(lines) + "\r\n")
    return sol


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    out = tmp_path_factory.mktemp("nmea") / "session"
    simulate_session(out, preset="paper", seed=3, camera_ids=("pan", "ir"), grid=(3, 2))
    return out


def test_checksum_helper_matches_a_published_sentence():
    # the GGA example of the NMEA 0183 standard's usual illustration
    assert checksum("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,") == "47"


@pytest.mark.parametrize("decimals", [5, pytest.param(6, marks=pytest.mark.slow),
                                      pytest.param(7, marks=pytest.mark.slow), 8])
def test_read_nmea_agrees_with_read_pos(session, tmp_path, decimals):
    path = tmp_path / "target.nmea"
    ref = pos_to_nmea(session / "gnss" / "target.pos", path, decimals=decimals, talkers=("GP", "GN", "GL"),
                      zda_every=25)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sol = read_nmea(path)
    assert isinstance(sol, NmeaSolution) and sol.layout == "nmea" and sol.time_scale == "UTC"
    assert sol.minute_decimals == decimals
    a, b = sol.epochs, ref.epochs
    assert len(a) == len(b)
    np.testing.assert_array_equal(a["time"].to_numpy(), b["time"].to_numpy())  # GPST, leap seconds applied
    step_deg = 10.0 ** -decimals / 60
    assert np.abs(a["lat_deg"] - b["lat_deg"]).max() <= 0.5 * step_deg + 1e-12
    assert np.abs(a["lon_deg"] - b["lon_deg"]).max() <= 0.5 * step_deg + 1e-12
    assert np.abs(a["h_m"] - b["h_m"]).max() <= 0.5e-4 + 1e-9
    d_xyz = np.linalg.norm(a[["x_m", "y_m", "z_m"]].to_numpy() - b[["x_m", "y_m", "z_m"]].to_numpy(), axis=1)
    assert d_xyz.max() <= 1852 * 10.0 ** -decimals + 1e-4  # within the rounding of lat, lon and alt
    np.testing.assert_array_equal(a["Q"], b["Q"])
    assert set(b["Q"]) == {1, 2}  # the simulation's float epochs became quality 5 and back
    for c in ("sdn_m", "sde_m", "sdu_m"):
        np.testing.assert_allclose(a[c], b[c], atol=0.5e-4)
    # GST carries the .pos sd columns digit for digit (both 0.1 mm): only the rounded lat/lon of the rotation differ
    np.testing.assert_allclose(sol.cov_ecef_m2, ref.cov_ecef_m2, rtol=0, atol=1e-10)
    assert sol.rejected == ()
    # 5 decimals = a 1.85 cm step, coarser than the simulated 1 cm RTK sigma: warned; 8 decimals not
    precision = [w for w in caught if issubclass(w.category, NmeaPrecisionWarning)]
    assert bool(precision) == (decimals == 5) == bool(sol.warnings)
    if decimals == 5:
        assert "5 decimals of arc minutes" in sol.warnings[0] and "1.85 cm" in sol.warnings[0]


def _write(tmp_path, bodies, name="log.nmea"):
    p = tmp_path / name
    p.write_text("\n".join(b if b.startswith("$") else sentence(b) for b in bodies) + "\n")
    return p


def _epoch(clock, q=4, lat="4106.95882154", alt="23.1000", gst=True, talker="GN"):
    out = [f"{talker}GGA,{clock},{lat},N,01410.68400000,E,{q},12,0.8,{alt},M,46.9000,M,1.0,0000"]
    if gst:
        out.append(f"{talker}GST,{clock},0.5,0.012,0.010,0.0,0.011,0.010,0.020")
    return out


def test_dates_midnight_rollover_and_epochs_before_the_first_date(tmp_path):
    p = _write(tmp_path, _epoch("235958.50") + ["GNZDA,235959.00,31,12,2026,00,00"] + _epoch("235959.00")
               + _epoch("235959.50") + _epoch("000000.00") + _epoch("000000.50"))
    t = read_nmea(p).epochs["time"].to_numpy()
    expected_utc = np.array(["2026-12-31T23:59:58.5", "2026-12-31T23:59:59.0", "2026-12-31T23:59:59.5",
                             "2027-01-01T00:00:00.0", "2027-01-01T00:00:00.5"], dtype="datetime64[ns]")
    np.testing.assert_array_equal(t, expected_utc + np.timedelta64(18, "s"))  # GPST = UTC + 18 s
    # dated backwards across midnight: the first date sentence comes after the rollover
    rmc = "GPRMC,000000.00,A,4106.95882,N,01410.68400,E,0.0,0.0,010127,,,R"
    p = _write(tmp_path, _epoch("235959.50") + _epoch("000000.00") + [rmc])
    t = read_nmea(p).epochs["time"].to_numpy()
    np.testing.assert_array_equal(t, np.array(["2026-12-31T23:59:59.5", "2027-01-01T00:00:00.0"],
                                              dtype="datetime64[ns]") + np.timedelta64(18, "s"))


def test_height_is_altitude_plus_separation_and_coordinates_exact(tmp_path):
    sol = read_nmea(_write(tmp_path, ["GNZDA,120000.00,15,06,2026,00,00"] + _epoch("120000.00", alt="23.1234")))
    e = sol.epochs.iloc[0]
    assert e["h_m"] == pytest.approx(23.1234 + 46.9, abs=1e-9)
    assert e["lat_deg"] == pytest.approx(41 + 6.95882154 / 60, abs=1e-13)
    assert e["lon_deg"] == pytest.approx(14 + 10.684 / 60, abs=1e-13)
    assert (e["sdn_m"], e["sde_m"], e["sdu_m"]) == (0.011, 0.010, 0.020)


def test_other_fix_qualities_are_rejected_with_their_line(tmp_path):
    bodies = ["GNZDA,120000.00,15,06,2026,00,00"] + _epoch("120000.00") + _epoch("120000.20", q=1) \
        + _epoch("120000.40", q=5) + ["GNGGA,120000.60,,,,,0,00,,,M,,M,,"]
    sol = read_nmea(_write(tmp_path, bodies))
    assert list(sol.epochs["Q"]) == [1, 2]
    assert [line for line, _ in sol.rejected] == [4, 8]
    assert "quality 1 (single point)" in sol.rejected[0][1] and "quality 0 (invalid)" in sol.rejected[1][1]


@pytest.mark.parametrize("bodies, line, text", [
    (["GNZDA,120000.00,15,06,2026,00,00",
      "$GNGGA,120000.00,4106.95882154,N,01410.68400000,E,4,12,0.8,23.1,M,46.9,M,1.0,0000*00"], 2, "bad checksum *00"),
    (["GNZDA,120000.00,15,06,2026,00,00", "$GNGGA,120000.00,4106.9,N,01410.6,E,4,12,0.8,23.1,M,46.9,M,1.0,0000"],
     2, "with a checksum"),
    (["GNZDA,120000.00,15,06,2026,00,00"] + _epoch("120000.00", gst=False), 2, "no GST sentence"),
    (["GNZDA,120000.00,15,06,2026,00,00", "GNGGA,120000.00,4106.95882154,N,01410.684,E,4,12,0.8,23.1,M,,M,1.0,0000",
      "GNGST,120000.00,0.5,0.012,0.010,0.0,0.011,0.010,0.020"], 2, "no geoid separation"),
    (_epoch("120000.00"), None, "no date"),
    (["GNZDA,120000.00,15,06,2026,00,00"] + _epoch("120000.00", lat="9106.95882154"), 2, "beyond 90"),
    (["GNZDA,120000.00,15,06,2026,00,00"] + _epoch("120000.00") + _epoch("120000.00", talker="GP"), 4, "second GGA"),
    (["GNZDA,120000.00,15,06,2026,00,00"] + _epoch("120000.00", q=1), None, "no RTK fixed or float epoch"),
])
def test_bad_files_are_one_line_input_errors(tmp_path, bodies, line, text):
    p = _write(tmp_path, bodies)
    with pytest.raises(InputError) as err:
        read_nmea(p)
    assert err.value.file == str(p) and err.value.line == line and text in str(err.value)
    assert "\n" not in str(err.value)


def test_read_gnss_dispatches_on_the_extension(session, tmp_path):
    pos = session / "gnss" / "pan.pos"
    assert read_gnss(pos).layout == "llh"
    nmea = tmp_path / "pan.NMEA"
    pos_to_nmea(pos, nmea)
    assert read_gnss(nmea).layout == "nmea"
    other = tmp_path / "pan.txt"
    other.write_text("")
    with pytest.raises(InputError, match=r"accepted \.pos, \.nmea"):
        read_gnss(other)


def _loader_reads_nmea() -> bool:
    return "read_gnss" in inspect.getsource(boresight.formats.session)


@pytest.mark.slow
@pytest.mark.skipif(not _loader_reads_nmea(), reason="the session loader does not route through read_gnss yet")
def test_session_with_nmea_files_solves_like_the_original(session, tmp_path):
    from boresight.estimate.pipeline import solve_session
    copy = tmp_path / "nmea-session"
    shutil.copytree(session, copy)
    toml = (copy / "session.toml").read_text()
    for pos in sorted((copy / "gnss").glob("*.pos")):
        pos_to_nmea(pos, pos.with_suffix(".nmea"), decimals=8)
        pos.unlink()
        toml = toml.replace(f'"gnss/{pos.name}"', f'"gnss/{pos.stem}.nmea"')
    assert ".pos" not in toml
    (copy / "session.toml").write_text(toml)
    a = solve_session(session, uncertainty=False).cameras
    b = solve_session(copy, uncertainty=False).cameras
    for cid in a:
        np.testing.assert_allclose(b[cid].ypr_deg, a[cid].ypr_deg, atol=0.005)
        assert b[cid].n_used == a[cid].n_used

