"""NMEA logs in the style of real RTK receivers, with the quirks each has: u-blox ZED-F9P (GN talkers, RMC
before GGA, VTG/GSA/GSV/GLL between, high-precision 7-decimal minutes, ZDA), Septentrio mosaic (GP talker,
ZDA), Trimble (PTNL,GGK proprietary sentences), Skytraq (3-decimal seconds, empty GSTs before the fix,
the date only in RMC), gpsd-style ``#`` comment lines; north, south, east and west. Expected values are
computed here from the text written (degrees + minutes / 60, GPST = UTC + 18 s), not by the reader."""

from functools import reduce

import numpy as np
import pytest

from boresight.errors import InputError
from boresight.formats.nmea import read_nmea

LEAP = np.timedelta64(18, "s")


def s(body: str) -> str:
    """A sentence with its checksum (XOR of the bytes between '$' and '*'), computed here."""
    return f"${body}*{reduce(lambda a, b: a ^ b, body.encode(), 0):02X}"


def deg(text: str, hemi: str, degree_digits: int) -> float:
    v = int(text[:degree_digits]) + float(text[degree_digits:]) / 60.0
    return -v if hemi in "SW" else v


def _write(tmp_path, lines, name):
    p = tmp_path / name
    p.write_text("\r\n".join(x if x.startswith(("$", "#")) or not x else s(x) for x in lines) + "\r\n")
    return p


def test_ublox_zed_f9p_gn_talkers_zda_west(tmp_path):
    lat, lon = ("3723.4656789", "N"), ("12158.3416789", "W")  # high-precision NMEA: 7 decimals of minutes
    lines = []
    for k, (clock, q) in enumerate((("175958.00", 4), ("175959.00", 4), ("180000.00", 5))):
        lines += [f"GNRMC,{clock},A,{lat[0]},{lat[1]},{lon[0]},{lon[1]},0.004,,150626,,,R,V",
                  "GNVTG,,T,,M,0.004,N,0.007,K,D",
                  f"GNGGA,{clock},{lat[0]},{lat[1]},{lon[0]},{lon[1]},{q},12,0.58,12.{k}40,M,-32.100,M,1.0,0000",
                  "GNGSA,A,3,05,13,15,18,23,24,,,,,,,1.02,0.58,0.84,1",
                  "GPGSV,3,1,11,05,41,047,44,13,34,289,40,15,71,208,47,18,26,137,39,1",
                  f"GNGLL,{lat[0]},{lat[1]},{lon[0]},{lon[1]},{clock},A,R",
                  f"GNGST,{clock},11,0.010,0.008,87.4,0.009,0.011,0.02{k}",
                  f"GNZDA,{clock},15,06,2026,00,00"]
    sol = read_nmea(_write(tmp_path, lines, "f9p.ubx.nmea"))
    e = sol.epochs
    assert list(e["Q"]) == [1, 1, 2] and sol.rejected == () and sol.minute_decimals == 7
    assert e["lat_deg"][0] == pytest.approx(37 + 23.4656789 / 60, abs=1e-12)
    assert e["lon_deg"][0] == pytest.approx(-(121 + 58.3416789 / 60), abs=1e-12)
    np.testing.assert_allclose(e["h_m"], [12.04 - 32.1, 12.14 - 32.1, 12.24 - 32.1], atol=1e-9)
    np.testing.assert_allclose(e["sdu_m"], [0.020, 0.021, 0.022])
    assert (e["sdn_m"] == 0.009).all() and (e["sde_m"] == 0.011).all()
    np.testing.assert_array_equal(e["time"].to_numpy(), np.array(
        ["2026-06-15T17:59:58", "2026-06-15T17:59:59", "2026-06-15T18:00:00"], dtype="datetime64[ns]") + LEAP)


def test_septentrio_gp_talker_south_east(tmp_path):
    lat, lon = ("3351.8654321", "S"), ("15112.5123456", "E")
    lines = []
    for clock in ("001529.30", "001529.40"):
        lines += [f"GPGGA,{clock},{lat[0]},{lat[1]},{lon[0]},{lon[1]},4,24,0.6,54.3210,M,22.4000,M,01.2,0001",
                  f"GPGST,{clock},0.008,0.007,0.006,12.3,0.0071,0.0062,0.0153",
                  f"GPZDA,{clock},02,01,2027,00,00"]
    sol = read_nmea(_write(tmp_path, lines, "mosaic.nmea"))
    e = sol.epochs
    assert len(e) == 2 and (e["Q"] == 1).all()
    assert e["lat_deg"][0] == pytest.approx(-(33 + 51.8654321 / 60), abs=1e-12)
    assert e["lon_deg"][0] == pytest.approx(151 + 12.5123456 / 60, abs=1e-12)
    assert e["h_m"][0] == pytest.approx(54.321 + 22.4, abs=1e-9) and e["age_s"][0] == pytest.approx(1.2)
    assert (e["sdn_m"][0], e["sde_m"][0], e["sdu_m"][0]) == (0.0071, 0.0062, 0.0153)
    assert e["time"][1] == np.datetime64("2027-01-02T00:15:29.400") + LEAP


def test_trimble_with_ptnl_sentences_south_west(tmp_path):
    lat, lon = ("3326.1234567", "S"), ("07039.7654321", "W")
    lines = []
    for clock in ("143015.00", "143016.00"):
        lines += [f"PTNL,GGK,{clock},061526,{lat[0]},{lat[1]},{lon[0]},{lon[1]},3,14,0.9,EHT601.234,M",
                  f"GPGGA,{clock},{lat[0]},{lat[1]},{lon[0]},{lon[1]},4,14,0.9,570.000,M,31.234,M,2.0,0031",
                  f"GPGST,{clock},0.012,0.015,0.010,88.1,0.010,0.012,0.025",
                  f"GPZDA,{clock},15,06,2026,-04,00"]
    sol = read_nmea(_write(tmp_path, lines, "trimble.nmea"))
    e = sol.epochs
    assert len(e) == 2 and sol.rejected == ()
    assert e["lat_deg"][0] == pytest.approx(deg(*lat, 2), abs=1e-12) and deg(*lat, 2) < 0
    assert e["lon_deg"][0] == pytest.approx(deg(*lon, 3), abs=1e-12) and deg(*lon, 3) < 0
    assert e["h_m"][0] == pytest.approx(601.234, abs=1e-9)  # the GGK ellipsoidal height, from GGA alt + sep
    assert e["time"][0] == np.datetime64("2026-06-15T14:30:15") + LEAP  # ZDA's local zone is not applied (UTC)


def skytraq_lines():
    """A Skytraq RTK board from power-on: gpsd comment lines, single-point epochs with empty GSTs, an RTK
    float epoch whose GST is still empty, then float and fixed; the date only in RMC; 3-decimal seconds."""
    lat, lon = ("2502.1234567", "N"), ("12131.7654321", "E")
    lines = ["# Logged by gpsd 3.25, device /dev/ttyUSB0", "#", ""]
    epochs = (("232710.000", 1, False), ("232711.000", 1, False), ("232712.000", 5, False),
              ("232713.000", 5, True), ("232714.000", 4, True))
    for clock, q, has_sigma in epochs:
        lines += [f"GNGGA,{clock},{lat[0]},{lat[1]},{lon[0]},{lon[1]},{q},18,0.7,35.120,M,15.300,M,,",
                  f"GPGST,{clock},1.2,0.9,0.7,30.0,0.014,0.013,0.030" if has_sigma else f"GPGST,{clock},,,,,,,",
                  f"GNRMC,{clock},A,{lat[0]},{lat[1]},{lon[0]},{lon[1]},0.00,0.00,311226,,,{'R' if q == 4 else 'F'}"]
    return lines


def test_skytraq_empty_gsts_comments_and_date_only_in_rmc(tmp_path):
    lines = skytraq_lines()
    assert s(lines[10]) == "$GPGST,232712.000,,,,,,,*4E"  # the sentence, checksum and all
    sol = read_nmea(_write(tmp_path, lines, "skytraq.nmea"))
    e = sol.epochs
    assert sol.comments == 2
    assert list(e["Q"]) == [2, 1] and list(e["line"]) == [13, 16]
    assert [line for line, _ in sol.rejected] == [4, 7, 10]
    assert "quality 1 (single point)" in sol.rejected[0][1]
    assert sol.rejected[2][1] == "GST on line 11 has empty sigma fields: no position sigma"
    assert e["time"][1] == np.datetime64("2026-12-31T23:27:14") + LEAP
    assert e["sdu_m"][1] == 0.030 and e["age_s"][1] == 0.0


def test_refused_only_when_no_rtk_epoch_remains(tmp_path):
    lines = skytraq_lines()[:12]  # the two single-point epochs and the float one with an empty GST
    with pytest.raises(InputError) as err:
        read_nmea(_write(tmp_path, lines, "nofix.nmea"))
    assert "no RTK fixed or float epoch (3 GGA epochs rejected, first: line 4" in str(err.value)
    # an epoch without any GST while others have one is rejected, not the file
    lines = skytraq_lines()
    del lines[13]  # the GST of 232713 (float)
    sol = read_nmea(_write(tmp_path, lines, "gap.nmea"))
    assert list(sol.epochs["Q"]) == [1]
    assert sol.rejected[-1] == (13, "no GST sentence for this epoch: no position sigma")
