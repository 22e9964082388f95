"""The importers' axes and hemispheres: NMEA and ROS NavSatFix positions and covariances with sde != sdn, EN/EU/NU
terms and fixes west and south of Greenwich, checked against an ENU -> ECEF matrix written out here and pymap3d.

Each test fails on a one-line mutation that passed the suite before it (docs/testing.md, issue 24): ``W`` not
negated, E and N swapped in the NMEA covariance, a NavSatFix covariance read as NED, type-3 off-diagonals dropped.
"""

from functools import reduce

import numpy as np
import pymap3d
import pytest
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore

from boresight.formats.nmea import read_nmea
from boresight.formats.rosbag import import_rosbag
from boresight.formats.rtklib import read_pos


def R_enu_ecef(lat_deg, lon_deg):
    """Rows: the East, North and Up unit vectors in ECEF (the textbook formulas, written out)."""
    la, lo = np.radians(lat_deg), np.radians(lon_deg)
    return np.array([[-np.sin(lo), np.cos(lo), 0.0],
                     [-np.sin(la) * np.cos(lo), -np.sin(la) * np.sin(lo), np.cos(la)],
                     [np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)]])


def ecef_cov(cov_enu, lat_deg, lon_deg):
    R = R_enu_ecef(lat_deg, lon_deg)
    return R.T @ cov_enu @ R


# ------------------------------------------------------------------------------------------------ NMEA

def _nmea(body):
    return f"${body}*{reduce(lambda a, b: a ^ b, body.encode(), 0):02X}"


# (lat 'ddmm.mmmm', N/S, lon 'dddmm.mmmm', E/W) -> signed degrees, by hand
FIXES = [("1230.0000000", "S", "07701.5000000", "W", -12.5, -77.025),         # Lima: south and west
         ("4736.0000000", "N", "12218.0000000", "W", 47.6, -122.3),           # Seattle: north and west
         ("3351.6000000", "S", "15112.6000000", "E", -33.86, 151.21)]          # Sydney: south and east
SEP_M, ALT_M = 20.0, 100.0
SDN_M, SDE_M, SDU_M = 0.012, 0.031, 0.047                                     # lat, lon, alt sigmas: all different


def _nmea_log(path, lat, ns, lon, ew):
    lines = []
    for k in range(3):
        t = f"1200{k:02d}.00"
        lines += [_nmea(f"GNGGA,{t},{lat},{ns},{lon},{ew},4,12,0.8,{ALT_M:.4f},M,{SEP_M:.4f},M,1.0,0000"),
                  _nmea(f"GNGST,{t},0.5,{SDE_M:.4f},{SDN_M:.4f},90.0,{SDN_M:.4f},{SDE_M:.4f},{SDU_M:.4f}"),
                  _nmea(f"GNZDA,{t},15,06,2026,00,00")]
    path.write_text("\r\n".join(lines) + "\r\n")
    return path


@pytest.mark.parametrize("lat, ns, lon, ew, lat_deg, lon_deg", FIXES, ids=["SW", "NW", "SE"])
def test_nmea_hemispheres_give_signed_degrees_and_the_ecef_point(tmp_path, lat, ns, lon, ew, lat_deg, lon_deg):
    sol = read_nmea(_nmea_log(tmp_path / "log.nmea", lat, ns, lon, ew))
    e = sol.epochs
    np.testing.assert_allclose(e["lat_deg"], lat_deg, rtol=0, atol=1e-12)
    np.testing.assert_allclose(e["lon_deg"], lon_deg, rtol=0, atol=1e-12)
    expected = pymap3d.geodetic2ecef(lat_deg, lon_deg, ALT_M + SEP_M)
    np.testing.assert_allclose(e[["x_m", "y_m", "z_m"]].to_numpy(), np.tile(expected, (3, 1)), rtol=0, atol=1e-6)


@pytest.mark.parametrize("lat, ns, lon, ew, lat_deg, lon_deg", FIXES, ids=["SW", "NW", "SE"])
def test_nmea_gst_sigmas_are_north_east_up_in_the_ecef_covariance(tmp_path, lat, ns, lon, ew, lat_deg, lon_deg):
    # GST's stdLat is North, stdLong East: cov_ENU = diag(sde^2, sdn^2, sdu^2), rotated here independently
    sol = read_nmea(_nmea_log(tmp_path / "log.nmea", lat, ns, lon, ew))
    np.testing.assert_allclose(sol.epochs["sdn_m"], SDN_M, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sol.epochs["sde_m"], SDE_M, rtol=0, atol=1e-12)
    expected = ecef_cov(np.diag([SDE_M ** 2, SDN_M ** 2, SDU_M ** 2]), lat_deg, lon_deg)
    # 1e-9 m^2 against variances of 1.4e-4 .. 2.2e-3 m^2: swapping E and N moves an element by ~5e-4 m^2
    np.testing.assert_allclose(sol.cov_ecef_m2, np.tile(expected, (3, 1, 1)), rtol=0, atol=1e-12)


# ------------------------------------------------------------------------------------------------ ROS NavSatFix

TS = get_typestore(Stores.ROS2_HUMBLE)
T0 = 1_781_512_200 * 10**9  # 2026-06-15 08:30 UTC
LAT, LON, ALT = -12.5, -77.025, 150.0
# a full ENU covariance (m^2): sde != sdn, and EN, EU, NU terms of different sizes and signs
SD_E, SD_N, SD_U = 0.030, 0.010, 0.050
COV_ENU = np.array([[SD_E ** 2, 0.4 * SD_E * SD_N, -0.2 * SD_E * SD_U],
                    [0.4 * SD_E * SD_N, SD_N ** 2, 0.3 * SD_N * SD_U],
                    [-0.2 * SD_E * SD_U, 0.3 * SD_N * SD_U, SD_U ** 2]])


def _header(stamp, frame="map"):
    T = TS.types
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=stamp // 10**9, nanosec=stamp % 10**9),
                                    frame_id=frame)


def _fix(stamp, alt, cov, cov_type):
    T = TS.types
    return T["sensor_msgs/msg/NavSatFix"](header=_header(stamp), status=T["sensor_msgs/msg/NavSatStatus"](
        status=2, service=1), latitude=LAT, longitude=LON, altitude=alt,
        position_covariance=np.asarray(cov, float).ravel(), position_covariance_type=cov_type)


def _imu(stamp):
    T = TS.types
    v = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    return T["sensor_msgs/msg/Imu"](header=_header(stamp), orientation=T["geometry_msgs/msg/Quaternion"](
        x=0.0, y=0.0, z=0.0, w=1.0), orientation_covariance=np.zeros(9), angular_velocity=v,
        angular_velocity_covariance=np.zeros(9), linear_acceleration=v, linear_acceleration_covariance=np.zeros(9))


def _bag(path, cov_type):
    msgs = []
    for k in range(300):
        s = T0 + k * 10**8
        msgs += [("/imu", "sensor_msgs/msg/Imu", s, _imu(s)),
                 ("/target/fix", "sensor_msgs/msg/NavSatFix", s, _fix(s, ALT, COV_ENU, cov_type)),
                 ("/cam/fix", "sensor_msgs/msg/NavSatFix", s, _fix(s, ALT + 1.0, COV_ENU, cov_type))]
    s = T0 + 15 * 10**9
    img = np.zeros((6, 8), np.uint8)
    msgs.append(("/cam/image", "sensor_msgs/msg/Image", s, TS.types["sensor_msgs/msg/Image"](
        header=_header(s, "cam"), height=6, width=8, encoding="mono8", is_bigendian=0, step=8,
        data=np.frombuffer(img.tobytes(), np.uint8))))
    with Writer(path, version=9) as w:
        conns = {}
        for topic, msgtype, stamp, msg in sorted(msgs, key=lambda m: m[2]):
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=TS)
            w.write(conns[topic], stamp, TS.serialize_cdr(msg, msgtype))
    return path


def _imported(tmp_path, cov_type):
    from boresight.formats.intrinsics import write_intrinsics
    from boresight.geometry.camera import Intrinsics
    intr = tmp_path / "cam.yaml"
    write_intrinsics(intr, Intrinsics(8, 6, np.array([[10.0, 0, 3.5], [0, 10.0, 2.5], [0, 0, 1]]), np.zeros(5)))
    windows = tmp_path / "w.csv"
    windows.write_text("id,start,end\nA,2026-06-15T08:30:05,2026-06-15T08:30:25\n")
    out = tmp_path / "out"
    import_rosbag(_bag(tmp_path / "bag", cov_type), out, imu_topic="/imu", target_fix_topic="/target/fix",
                  cameras=[("cam", "/cam/fix", "/cam/image", str(intr))], heading_reference="true", windows=windows)
    return read_pos(out / "gnss" / "target.pos")


def _signed_sqrt(c):
    return np.sign(c) * np.sqrt(abs(c))


@pytest.mark.parametrize("cov_type", [3, 2], ids=["known", "diagonal-known"])
def test_navsatfix_covariance_is_enu_in_the_written_pos_and_in_ecef(tmp_path, cov_type):
    sol = _imported(tmp_path, cov_type)
    e = sol.epochs
    assert len(e) == 300
    np.testing.assert_allclose(e["lat_deg"], LAT, rtol=0, atol=1e-9)    # south and west stay negative
    np.testing.assert_allclose(e["lon_deg"], LON, rtol=0, atol=1e-9)
    # type 3 keeps the off-diagonals (EN, EU, NU); type 2 ("diagonal known") keeps only the diagonal
    cov = COV_ENU if cov_type == 3 else np.diag(np.diag(COV_ENU))
    half_step = 5e-5 + 1e-12                                             # the .pos sd columns are printed %8.4f
    expected = {"sde_m": SD_E, "sdn_m": SD_N, "sdu_m": SD_U, "sdne_m": _signed_sqrt(cov[0, 1]),
                "sdeu_m": _signed_sqrt(cov[0, 2]), "sdun_m": _signed_sqrt(cov[1, 2])}
    for col, value in expected.items():
        np.testing.assert_allclose(e[col], value, rtol=0, atol=half_step, err_msg=col)
    # the ECEF covariance: the input rotated by the matrix above, to the rounding of the printed sd: |d(s^2)| <=
    # 2 x 0.05 m x 5e-5 m per ENU element, at most 3x that per element after a rotation (Frobenius norm); swapping
    # E and N moves the diagonal by sde^2 - sdn^2 = 8e-4 m^2
    np.testing.assert_allclose(sol.cov_ecef_m2, np.tile(ecef_cov(cov, LAT, LON), (300, 1, 1)), rtol=0, atol=1.5e-5)
