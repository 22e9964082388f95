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
      "$GNGGA,120000.00,4106.95882154,N,01410.68400000,E,4,12,0.8,23.1,M,46.9,M,1.0,0000*00"],
     None, "line 2: GNGGA: bad checksum *00"),
    (["GNZDA,120000.00,15,06,2026,00,00", "$GNGGA,120000.00,4106.9,N,01410.6,E,4,12,0.8,23.1,M,46.9,M,1.0,0000"],
     None, "line 2: a sentence without a checksum"),
    (["GNZDA,120000.00,15,06,2026,00,00"] + _epoch("120000.00", gst=False), 2, "no GST sentence"),
    (["GNZDA,120000.00,15,06,2026,00,00", "GNGGA,120000.00,4106.95882154,N,01410.684,E,4,12,0.8,23.1,M,,M,1.0,0000",
      "GNGST,120000.00,0.5,0.012,0.010,0.0,0.011,0.010,0.020"], 2, "no geoid separation"),
    (_epoch("120000.00"), None, "no date"),
    (["GNZDA,120000.00,15,06,2026,00,00"] + _epoch("120000.00", lat="9106.95882154"), 2, "beyond 90"),
    (["GNZDA,120000.00,15,06,2026,00,00"] + _epoch("120000.00") + _epoch("120000.00", talker="GP", lat="4106.9"),
     4, "second GGA"),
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



# ---- the reader's rules one at a time, on hand-written files (mutation testing, docs/testing.md)

ZDA = "GNZDA,120000.00,15,06,2026,00,00"


def _gga(clock="120000.00", lat="4106.95882154", ns="N", lon="01410.68400000", ew="E", q=4, sats="12", alt="23.1000",
         alt_unit="M", sep="46.9000", sep_unit="M", age="1.0"):
    return f"GNGGA,{clock},{lat},{ns},{lon},{ew},{q},{sats},0.8,{alt},{alt_unit},{sep},{sep_unit},{age},0000"


def _gst(clock="120000.00", sdn="0.011", sde="0.010", sdu="0.020"):
    return f"GNGST,{clock},0.5,0.012,0.010,0.0,{sdn},{sde},{sdu}"


def _log(tmp_path, lines, name="log.nmea"):
    """Lines as written: a body (starting with a letter) gets '$' and its checksum; '#...', '' and '$...' are
    written as they are; latin-1 bytes (a logger's stray degree sign)."""
    p = tmp_path / name
    p.write_bytes("\n".join(sentence(x) if x[:1].isalpha() else x for x in lines).encode("latin-1") + b"\n")
    return p


def _xor(data: bytes) -> str:
    return f"{reduce(lambda a, b: a ^ b, data, 0):02X}"


_BODY = _gga(lat="4106.9588", lon="01410.6840")
_DEG = _BODY.replace("4106.9588", "41\N{DEGREE SIGN}06.9588")   # the checksum a logger wrote over the byte 0xB0
_DEG_LINE = f"${_DEG}*{_xor(_DEG.encode('latin-1'))}"


def test_rejected_fix_qualities_are_named_as_nmea_0183_names_them(tmp_path):
    # the GGA quality indicator of NMEA 0183: 0 invalid, 1 GPS fix (single point), 2 DGPS, 3 PPS, 6 estimated
    # (dead reckoning), 7 manual input, 8 simulation; anything else is not in the standard
    names = {0: "invalid", 1: "single point", 2: "DGPS", 3: "PPS", 6: "dead reckoning", 7: "manual input",
             8: "simulation", 9: "unknown"}
    lines = [ZDA, _gga(), _gst()]
    for k, q in enumerate(names):
        lines += [_gga(f"1200{k + 1:02d}.00", q=q), _gst(f"1200{k + 1:02d}.00")]
    sol = read_nmea(_log(tmp_path, lines))
    assert len(sol.epochs) == 1
    assert sol.rejected == tuple((4 + 2 * k, f"GGA fix quality {q} ({name}) is not RTK fixed (4) or float (5)")
                                 for k, (q, name) in enumerate(names.items()))


def test_comments_blank_lines_undated_epochs_and_the_pos_columns(tmp_path):
    lines = ["# gpsd 3.25", "", "GNZDA,115959.00,15,06,2026,00,00",   # a date, its epoch without a GGA
             "# gpspipe -r", _gga(), _gst(),
             "", "GNZDA,,15,06,2026,00,00",                               # a date sentence without a time
             _gga("120001.00", sats="", age=""), _gst("120001.00"),
             "GNZDA,120002.00,,,,,", _gga("120002.00"), _gst("120002.00")]            # a ZDA with an empty date
    sol = read_nmea(_log(tmp_path, lines))
    e = sol.epochs
    assert sol.comments == 2
    assert list(e["line"]) == [5, 9, 12]
    assert list(e["ns"]) == [12, 0, 12] and list(e["age_s"]) == [1.0, 0.0, 1.0]   # empty fields: 0
    assert (e[["sdne_m", "sdeu_m", "sdun_m"]].to_numpy() == 0).all() and e["ratio"].isna().all()
    np.testing.assert_array_equal(e["time"].to_numpy(), np.array(["2026-06-15T12:00:18", "2026-06-15T12:00:19",
                                                                   "2026-06-15T12:00:20"], dtype="datetime64[ns]"))


def test_epochs_without_a_usable_gst_are_rejected_with_their_reason(tmp_path):
    lines = [ZDA, _gga(), _gst(), _gga("120001.00"), "GNGST,120001.00,,,,,,,", _gga("120002.00"),
             _gga("120003.00"), _gst("120003.00")]
    sol = read_nmea(_log(tmp_path, lines))
    assert sol.rejected == ((4, "GST on line 5 has empty sigma fields: no position sigma"),
                            (6, "no GST sentence for this epoch: no position sigma"))
    assert list(sol.epochs["line"]) == [2, 7]


def test_the_antimeridian_is_not_beyond_180_deg(tmp_path):
    sol = read_nmea(_log(tmp_path, [ZDA, _gga(lon="18000.00000000"), _gst()]))
    assert sol.epochs["lon_deg"].tolist() == [180.0]


def test_precision_warnings_name_the_steps_and_the_sigmas(tmp_path):
    # 4 decimals of arc minutes: a step of 1852 m x 1e-4 = 18.52 cm, +-9.26 cm; whole metres of altitude and
    # separation: 100 cm; the GST sigmas are 1.00 cm (the smaller of north 1.1 and east 1.0) and 2.00 cm (up)
    p = _log(tmp_path, [ZDA, _gga(lat="4106.9588", lon="01410.6840", alt="23", sep="47"), _gst()])
    with pytest.warns(NmeaPrecisionWarning) as caught:
        sol = read_nmea(p)
    assert sol.warnings == (
        f"{p}: latitude/longitude have 4 decimals of arc minutes, a step of 18.52 cm, coarser than the file's own "
        "GST sigma (median 1.00 cm): the rounding adds up to +-9.26 cm; set the receiver to output more decimals "
        "(7 or 8)",
        f"{p}: altitude has 0 decimals, a step of 100.00 cm, coarser than the file's own GST altitude sigma "
        "(median 2.00 cm)",
        f"{p}: geoid separation has 0 decimals, a step of 100.00 cm, coarser than the file's own GST altitude "
        "sigma (median 2.00 cm)")
    assert [str(w.message) for w in caught] == list(sol.warnings) and {w.filename for w in caught} == {__file__}
    # one decimal of altitude: a step of 10 cm; 8 decimals of arc minutes (0.002 cm) are finer than the sigma
    p = _log(tmp_path, [ZDA, _gga(alt="23.1", sep="46.9000"), _gst()], name="decimetres.nmea")
    with pytest.warns(NmeaPrecisionWarning):
        assert read_nmea(p).warnings == (f"{p}: altitude has 1 decimals, a step of 10.00 cm, coarser than the "
                                         "file's own GST altitude sigma (median 2.00 cm)",)
    # each field judged on its own: four decimals of altitude and a separation written "0.0" (exact: the
    # receiver gives the ellipsoidal height) are not "1 decimals, a step of 10.00 cm"
    p = _log(tmp_path, [ZDA, _gga(alt="70.1234", sep="0.0"), _gst()], name="ellipsoidal.nmea")
    with warnings.catch_warnings():
        warnings.simplefilter("error", NmeaPrecisionWarning)
        assert read_nmea(p).warnings == ()
    # a separation written with 1 decimal is judged alone
    p = _log(tmp_path, [ZDA, _gga(alt="23.1000", sep="46.9"), _gst()], name="separation.nmea")
    with pytest.warns(NmeaPrecisionWarning):
        assert read_nmea(p).warnings == (f"{p}: geoid separation has 1 decimals, a step of 10.00 cm, coarser than "
                                         "the file's own GST altitude sigma (median 2.00 cm)",)
    # a step equal to the sigma is not coarser than it: 18.52 cm, and 1 cm (two decimals of altitude)
    p = _log(tmp_path, [ZDA, _gga(lat="4106.9588", lon="01410.6840", alt="23.10", sep="46.90"),
                        _gst(sdn="0.1852", sde="0.1852", sdu="0.010")], name="equal.nmea")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert read_nmea(p).warnings == ()
    assert not [w for w in caught if issubclass(w.category, NmeaPrecisionWarning)]


_LATE = ("time not after the previous epoch (duplicate, out of order, or a gap of more than 24 h without a date "
         "sentence)")


@pytest.mark.parametrize("lines, line, field, message", [
    ([ZDA, _gga(lat="04106.95882154"), _gst()], 2, "GGA.lat", "'04106.95882154' is not ddmm.mmmm"),
    ([ZDA, _gga(ew="X"), _gst()], 2, "GGA.lon", "hemisphere 'X' is not E or W"),
    ([ZDA, _gga(lat="4160.00000000"), _gst()], 2, "GGA.lat", "'4160.00000000': 60.0 minutes >= 60"),
    ([ZDA, _gga(lon="18030.0000"), _gst()], 2, "GGA.lon", "'18030.0000' is beyond 180.0 deg"),
    ([ZDA, "GNGGA,120000.00,4106.9588,N,01410.6840,E,4,12,0.8,23.1,M,46.9", _gst()], 2, "GGA",
     "GGA has 11 fields, expected 14"),
    ([ZDA, _gga(alt=""), _gst()], 2, "GGA.alt", "'' is not a number"),
    ([ZDA, _gga(alt_unit="F"), _gst()], 2, "GGA.altUnit", "unit 'F' is not metres 'M'"),
    ([ZDA, _gga(sep_unit="F"), _gst()], 2, "GGA.sepUnit", "unit 'F' is not metres 'M'"),
    ([ZDA, _gga(sep=""), _gst()], 2, "GGA.sep", "no geoid separation: the ellipsoidal height (alt + sep) is unknown"),
    ([ZDA, _gga(q="X"), _gst()], 2, "GNGGA",
     "malformed GNGGA sentence (Incorrect type for attribute quality in msgID GGA.)"),
    ([ZDA, _gga(), _gst(sdn="-0.011")], 3, "GST.stdLat",
     "-0.011 is not a standard deviation in metres (no RTK sigma for this epoch)"),
    ([ZDA, _gga(), _gst(sdu="nan")], 3, "GST.stdAlt",
     "nan is not a standard deviation in metres (no RTK sigma for this epoch)"),
    (["GNZDA,120000.00,,06,2026,00,00", ZDA, _gga(), _gst()], 1, "ZDA", "2026-6- is not a date"),
    ([ZDA, _gga(clock=""), _gst()], 2, "GGA.time", "GGA without a time"),
    ([ZDA, _gga(), _gst(clock="")], 3, "GST.time", "GST without a time"),
    ([ZDA, _gga(), _gst(), _gga()], 4, "GGA", "second GGA sentence for the epoch 120000.00 (first on line 2)"),
    # what is not a checksum-valid sentence is skipped and counted; with nothing else the file has no GGA
    ([ZDA, f"${_BODY}*00"], None, None, "no GGA sentence (positions); 1 lines skipped (first: line 2: GNGGA: bad "
     f"checksum *00 (the sentence's is *{checksum(_BODY)}): corrupted sentence)"),
    ([ZDA, _DEG_LINE], None, None,   # the byte 0xB0 is no sentence's: the whole line is noise
     f"no GGA sentence (positions); 1 lines skipped (first: line 2: {len(_DEG_LINE)} bytes skipped: no NMEA "
     "sentence (binary data, RTCM or line noise))"),
    ([ZDA, "$GNGGA,120000.00"], None, None,
     "no GGA sentence (positions); 1 lines skipped (first: line 2: a sentence without a checksum '*hh')"),
    ([ZDA, _gst()], None, None, "no GGA sentence (positions)"),
    ([_gga(), _gst()], None, None,
     "no date: the file has no ZDA or RMC sentence with a date (GGA has only the time of day)"),
    ([ZDA, _gga(q=1), _gst()], None, None, "no RTK fixed or float epoch (1 GGA epochs rejected, first: line 2: GGA "
                                           "fix quality 1 (single point) is not RTK fixed (4) or float (5))"),
    ([ZDA, _gga()], 2, "GST",
     "the epoch 120000.00 has a GGA but the file has no GST sentence: no position sigma (set the receiver to output "
     "GST, or state it in the session: [errors] target_sigma_m for the target, camera_sigma_m for a camera's "
     "survey)"),
    # the middle epoch out of order on one date; the same time written twice with other decimals, after and
    # before the first date sentence
    ([ZDA.replace("120000", "120001"), _gga("120001.00"), _gst("120001.00"), ZDA, _gga(), _gst(),
      ZDA.replace("120000", "120002"), _gga("120002.00"), _gst("120002.00")], 5, "GGA.time", _LATE),
    ([ZDA, _gga(), _gst(), _gga("120000.0"), _gst("120000.0")], 4, "GGA.time", _LATE),
    ([_gga("115959.0"), _gst("115959.0"), _gga("115959.00"), _gst("115959.00"), ZDA, _gga(), _gst()], 3,
     "GGA.time", _LATE),
])
def test_each_refusal_names_its_line_field_and_reason(tmp_path, lines, line, field, message):
    p = _log(tmp_path, lines)
    with pytest.raises(InputError) as err:
        read_nmea(p)
    assert (err.value.file, err.value.line, err.value.field, err.value.message) == (str(p), line, field, message)


def test_a_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError) as err:
        read_nmea(tmp_path / "none.nmea")
    assert (err.value.file, err.value.message) == (str(tmp_path / "none.nmea"), "NMEA file not found")


def test_a_gga_without_its_dgps_age_and_station_fields_reads_with_age_0(tmp_path):
    """12 fields, the last two of NMEA 0183's 14 left off (not merely empty): the fix is read, age 0 (it was an
    AttributeError from the NMEA library's message before)."""
    short = _gga().rsplit(",", 2)[0]
    assert short.count(",") == 12 and short.endswith(",M")
    sol = read_nmea(_log(tmp_path, [ZDA, short, _gst()]))
    assert list(sol.epochs["age_s"]) == [0.0] and list(sol.epochs["ns"]) == [12] and not sol.rejected
