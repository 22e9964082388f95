"""[ahrs] columns / angle_unit / time_format: an AHRS logger's own CSV export is read as it is. The same log
written three ways (format v1; radians with Unix time and extra columns; GPS week + time of week) must load to
the same samples, against times converted independently (the leap-second offset written out by hand)."""

import math
import tomllib

import numpy as np
import pytest
import tomli_w

from boresight.errors import InputError
from boresight.formats.session import load_session
from boresight.simulate import simulate_session

GPS_MINUS_UTC_2026_S = 18                 # IERS Bulletin C: unchanged since 2017-01-01
GPS_EPOCH_UNIX_S = 315964800              # 1980-01-06T00:00:00 UTC


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    out = tmp_path_factory.mktemp("ahrs") / "s"
    simulate_session(out, preset="paper", seed=2, camera_ids=("pan",), grid=(3, 2))
    return out


def rewrite(folder, header, rows, **ahrs_keys):
    (folder / "log.csv").write_text(header + "\n" + "\n".join(rows) + "\n")
    doc = tomllib.loads((folder / "session.toml").read_text())
    doc["ahrs"].update(file="log.csv", **ahrs_keys)
    (folder / "session.toml").write_text(tomli_w.dumps(doc))


def v1_rows(folder):
    lines = (folder / "ahrs.csv").read_text().splitlines()[1:]
    return [line.split(",") for line in lines]


def gpst_seconds(iso):  # seconds since the GPS epoch of a GPST ISO time, by hand
    day, clock = iso.split("T")
    y, mo, d = map(int, day.split("-"))
    hh, mm, ss = clock.split(":")
    days = (np.datetime64(f"{y:04d}-{mo:02d}-{d:02d}") - np.datetime64("1980-01-06")).astype(int)
    return days * 86400 + int(hh) * 3600 + int(mm) * 60 + float(ss)


def test_radians_unix_time_and_extra_columns_load_like_format_v1(session, tmp_path):
    import shutil
    ref = load_session(session).ahrs
    folder = tmp_path / "s"
    shutil.copytree(session, folder)
    rows = []
    for t, h, p, r in v1_rows(session):
        unix = gpst_seconds(t) + GPS_EPOCH_UNIX_S - GPS_MINUS_UTC_2026_S
        rows.append(f"21.5,{math.radians(float(p))!r},{unix:.3f},{math.radians(float(r))!r},{math.radians(float(h))!r}")
    rewrite(folder, "temp_c,pitch_rad,stamp,roll_rad,yaw_rad", rows, angle_unit="rad", time_format="unix_s",
            columns={"time": "stamp", "heading": "yaw_rad", "pitch": "pitch_rad", "roll": "roll_rad"})
    got = load_session(folder).ahrs
    assert np.all(got["time"].to_numpy() == ref["time"].to_numpy())
    for c in ("heading_deg", "pitch_deg", "roll_deg"):
        np.testing.assert_allclose(got[c], ref[c], atol=1e-12)


def test_gps_week_and_time_of_week(session, tmp_path):
    import shutil
    ref = load_session(session).ahrs
    folder = tmp_path / "s"
    shutil.copytree(session, folder)
    rows = []
    for t, h, p, r in v1_rows(session):
        s = gpst_seconds(t)
        rows.append(f"{int(s // 604800)},{s % 604800:.3f},{h},{p},{r}")
    rewrite(folder, "week,tow,heading_deg,pitch_deg,roll_deg", rows, time_format="gps_week_tow",
            columns={"week": "week", "tow": "tow"})
    got = load_session(folder).ahrs
    assert np.all(got["time"].to_numpy() == ref["time"].to_numpy())


@pytest.mark.parametrize("keys,header,match", [
    (dict(columns={"time": "stamp"}), "time,heading_deg,pitch_deg,roll_deg", "no column 'stamp'"),
    (dict(angle_unit="grad"), "time,heading_deg,pitch_deg,roll_deg", "not one of"),
    (dict(columns={"yaw": "y"}), "time,heading_deg,pitch_deg,roll_deg", "unknown key 'yaw'"),
    (dict(angle_unit="rad"), "time,heading_deg,pitch_deg,roll_deg", "outside"),   # degrees declared radians
])
def test_a_wrong_mapping_is_one_line_naming_the_key_or_column(session, tmp_path, keys, header, match):
    import shutil
    folder = tmp_path / "s"
    shutil.copytree(session, folder)
    rewrite(folder, header, [",".join(r) for r in v1_rows(session)], **keys)
    with pytest.raises(InputError, match=match):
        load_session(folder)
