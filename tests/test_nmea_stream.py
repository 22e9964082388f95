"""NMEA streams as serial ports carry them: binary messages, RTCM and noise between the sentences, corrupted
checksums, logs without GST, partly empty GSTs. Checksums are computed here (XOR between '$' and '*')."""

import struct
import warnings
from functools import reduce

import numpy as np
import pytest

from boresight.errors import InputError
from boresight.formats.gnss import read_gnss
from boresight.formats.nmea import read_nmea
from boresight.formats.nmea_scan import frame_nmea


def s(body: str) -> str:
    return f"${body}*{reduce(lambda a, b: a ^ b, body.encode(), 0):02X}"


ZDA = s("GNZDA,120000.00,15,06,2026,00,00")


def gga(clock="120000.00", q=4):
    return s(f"GNGGA,{clock},4106.95882154,N,01410.68400000,E,{q},12,0.8,23.1000,M,46.9000,M,1.0,0000")


def gst(clock="120000.00", sdn="0.011", sde="0.010", sdu="0.020"):
    return s(f"GNGST,{clock},0.5,0.012,0.010,0.0,{sdn},{sde},{sdu}")


def ubx(cls: int, mid: int, payload: bytes) -> bytes:
    """A UBX frame (sync 0xB5 0x62, class, id, length, payload, Fletcher checksum), as u-blox ports send."""
    body = bytes([cls, mid]) + struct.pack("<H", len(payload)) + payload
    a = b = 0
    for x in body:
        a = (a + x) & 0xFF
        b = (b + a) & 0xFF
    return b"\xb5\x62" + body + bytes([a, b])


def test_binary_between_and_before_sentences_is_skipped_and_counted(tmp_path):
    noise = ubx(0x01, 0x07, bytes(range(92)))            # NAV-PVT sized, holds '\n' (0x0A) and '$' (0x24)
    rtcm = b"\xd3\x00\x13" + bytes(19) + b"\x01\x02\x03"  # an RTCM 3 frame
    assert b"\n" in noise and b"$" in noise
    data = (ZDA.encode() + b"\r\n" + noise + gga().encode() + b"\r\n" + rtcm + b"\r\n" + gst().encode() + b"\r\n"
            + noise + b"\r\n" + gga("120001.00").encode() + b"\r\n" + gst("120001.00").encode() + b"\r\n")
    p = tmp_path / "ubx.nmea"
    p.write_bytes(data)
    sol = read_nmea(p)
    assert len(sol.epochs) == 2 and list(sol.epochs["Q"]) == [1, 1] and sol.bad_checksums == 0
    # every byte not in a sentence and not whitespace is counted, counted independently here
    sentences = b"".join(x.encode() for x in (ZDA, gga(), gst(), gga("120001.00"), gst("120001.00")))
    assert not any(c in sentences for c in b" \t\r\n\x00")
    assert sol.skipped_bytes == len(data) - len(sentences) - sum(data.count(c) for c in b" \t\r\n\x00")
    assert sol.skipped and all("binary data, RTCM or line noise" in r for _, r in sol.skipped)


def test_bad_checksums_are_counted_and_their_epoch_left_out(tmp_path):
    bad = gga("120001.00")[:-2] + "00"
    p = tmp_path / "noisy.nmea"
    p.write_text("\n".join([ZDA, gga(), gst(), bad, gst("120001.00"), gga("120002.00"), gst("120002.00")]) + "\n")
    sol = read_nmea(p)
    assert sol.bad_checksums == 1 and [n for n, _ in sol.skipped] == [4]
    assert "bad checksum *00" in sol.skipped[0][1]
    assert list(sol.epochs["line"]) == [2, 6]


def test_a_gst_with_one_empty_sigma_field_rejects_its_epoch(tmp_path):
    # a GST is unusable when ANY of its three sigma fields is empty (not only when all are): the epoch is
    # rejected with the reason, not refused as "'' is not a standard deviation"
    for empty in ({"sdn": ""}, {"sde": ""}, {"sdu": ""}, {"sdn": "", "sdu": ""}):
        p = tmp_path / "partial.nmea"
        p.write_text("\n".join([ZDA, gga(), gst(**empty), gga("120001.00"), gst("120001.00")]) + "\n")
        sol = read_nmea(p)
        assert sol.rejected == ((2, "GST on line 3 has empty sigma fields: no position sigma"),)
        assert list(sol.epochs["line"]) == [4]


def _no_gst(tmp_path):
    p = tmp_path / "trimble.nmea"
    p.write_text("\n".join([ZDA, gga(), gga("120001.00"), gga("120002.00", q=2)]) + "\n")
    return p


def test_a_log_without_gst_is_read_when_the_sigma_is_stated(tmp_path):
    p = _no_gst(tmp_path)
    with pytest.raises(InputError) as err:
        read_gnss(p)
    assert err.value.line == 2 and err.value.field == "GST"
    assert "[errors] target_sigma_m for the target, camera_sigma_m for a camera's survey" in str(err.value)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = read_gnss(p, sigma_stated=True)
    assert sol.sigma is None and list(sol.epochs["Q"]) == [1, 1]
    assert np.isnan(sol.epochs[["sdn_m", "sde_m", "sdu_m"]].to_numpy()).all() and np.isnan(sol.cov_ecef_m2).all()
    assert [n for n, _ in sol.rejected] == [4]


def test_frame_nmea_reports_lines_as_an_editor_numbers_them():
    data = b"#c\n\n" + ZDA.encode() + b"\nxx" + gga().encode() + b"yy\n$GNGGA,1\n" + gst()[:-2].encode() + b"ZZ\n"
    f = frame_nmea(data)
    assert [n for n, _ in f.sentences] == [3, 4] and f.comments == 1
    assert [n for n, _ in f.skipped] == [4, 5, 6] and f.no_checksum == 1 and f.skipped_bytes == 4 + len(gst())


def test_per_constellation_ggas_and_untimed_no_fix_ggas_are_left_out_with_their_line(tmp_path):
    # multi-GNSS receivers (Telit, SiRFstar V) write a GGA per talker for one epoch: the same position,
    # numSV differs; before the first fix receivers write '$GPGGA,,,,,,0,...' without a time
    repeat = s("GLGGA,120000.00,4106.95882154,N,01410.68400000,E,4,03,0.9,23.1000,M,46.9000,M,1.0,0000")
    p = tmp_path / "multi.nmea"
    p.write_text("\n".join([s("GPGGA,,,,,,0,,,,M,,M,,"), ZDA, gga(), repeat, gst(), gga("120001.00"),
                            gst("120001.00")]) + "\n")
    sol = read_nmea(p)
    assert list(sol.epochs["line"]) == [3, 6]
    assert sol.rejected == ((1, "GGA without a time (fix quality 0: no fix)"),
                            (4, "GGA repeating the one on line 3 (another constellation's talker)"))
    moved = repeat.replace("4106.95882154", "4106.95882999")
    p.write_text("\n".join([ZDA, gga(), s(moved[1:-3]), gst()]) + "\n")
    with pytest.raises(InputError, match="second GGA sentence for the epoch 120000.00 \\(first on line 2\\)"):
        read_nmea(p)


@pytest.mark.slow
def test_a_session_whose_target_log_has_no_gst_solves_with_the_stated_sigma(tmp_path):
    import json
    import shutil

    from test_nmea import pos_to_nmea

    from boresight.estimate.pipeline import solve_session
    from boresight.estimate.serialise import result_dict
    from boresight.formats.session import load_session
    from boresight.simulate import simulate_session
    pos_session = tmp_path / "pos"
    simulate_session(pos_session, preset="paper", seed=3, camera_ids=("pan",), grid=(3, 2))
    toml = (pos_session / "session.toml").read_text()
    assert "target_sigma_m" not in toml and "[errors]" in toml
    (pos_session / "session.toml").write_text(toml.replace("[errors]", "[errors]\ntarget_sigma_m = 0.02", 1))
    nmea_session = tmp_path / "nmea"
    shutil.copytree(pos_session, nmea_session)
    target = nmea_session / "gnss" / "target.pos"
    nmea = target.with_suffix(".nmea")
    pos_to_nmea(target, nmea, decimals=8)
    nmea.write_text("".join(x for x in nmea.read_text().splitlines(True) if "GST," not in x))
    target.unlink()
    stated = (pos_session / "session.toml").read_text().replace('"gnss/target.pos"', '"gnss/target.nmea"')
    assert stated != (pos_session / "session.toml").read_text()
    (nmea_session / "session.toml").write_text(stated.replace("target_sigma_m = 0.02\n", ""))
    with pytest.raises(InputError, match=r"no GST sentence.*\[errors\] target_sigma_m for the target"):
        load_session(nmea_session)
    (nmea_session / "session.toml").write_text(stated)
    a, b = solve_session(pos_session), solve_session(nmea_session)
    assert b.session.target.sigma is None
    np.testing.assert_allclose(b.cameras["pan"].ypr_deg, a.cameras["pan"].ypr_deg, atol=0.005)
    # the stated 2 cm replaces the sd columns in both: the same error budget
    np.testing.assert_allclose(b.cameras["pan"].uncertainty.covariance_deg2,
                               a.cameras["pan"].uncertainty.covariance_deg2, rtol=1e-2)
    json.dumps(result_dict(b), allow_nan=False)     # no NaN of the absent sd columns reaches result.json


def test_watch_reads_a_log_without_gst_as_the_session_loader_does(tmp_path):
    from boresight.watch.growing import WholeGnss
    p = _no_gst(tmp_path)
    stated = WholeGnss(p, tmp_path / "scratch", sigma_stated=True)
    assert stated.update() and stated.solution.sigma is None and len(stated.solution.epochs) == 2
    with pytest.raises(InputError, match="no GST sentence"):
        WholeGnss(p, tmp_path / "scratch2").update()
