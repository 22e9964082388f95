"""``boresight import-rosbag``: a ROS bag (IMU, NavSatFix, images) converted into a session folder."""

from __future__ import annotations

from ..formats.session_spec import ErrorSpec
from .common import guard, output_argument
from .numbers import real, spec_number

__all__ = ["add_parser", "IMU_FRAMES"]

#: ``boresight.formats.rosbag.IMU_FRAMES`` written out, so that the parser does not import numpy (a test checks it)
IMU_FRAMES = ("enu-flu", "ned-frd")


def add_parser(subparsers):
    """Register ``boresight import-rosbag`` on an argparse sub-parsers object (sets ``func``)."""
    p = subparsers.add_parser("import-rosbag", help="convert a ROS bag (IMU, NavSatFix, images) into a session folder")
    p.add_argument("bag", metavar="BAG", help="ROS 1 .bag, ROS 2 bag folder, .db3 or .mcap")
    output_argument(p, "out", kind="folder", metavar="OUT", help="output session folder")
    p.add_argument("--imu", required=True, metavar="TOPIC", help="sensor_msgs/Imu topic (the AHRS)")
    p.add_argument("--target-fix", required=True, metavar="TOPIC", help="NavSatFix topic of the target antenna")
    p.add_argument("--camera", action="append", nargs=4, required=True,
                   metavar=("ID", "FIX_TOPIC", "IMAGE_TOPIC", "INTRINSICS_YAML"),
                   help="a camera: id, NavSatFix topic of its projection centre survey, image topic, intrinsics")
    p.add_argument("--imu-frame", choices=IMU_FRAMES, default="enu-flu",
                   help="what the IMU quaternion rotates: body FLU into ENU (ROS, default) or FRD into NED")
    p.add_argument("--heading-reference", choices=("magnetic", "true"), default="magnetic")
    p.add_argument("--declination-deg", type=real(-180, 180, unit="deg", words=("wmm",)), metavar="X|wmm",
                   help="magnetic declination (deg, east +) or 'wmm'")
    p.add_argument("--declination-sigma-deg", type=spec_number(ErrorSpec, "declination_sigma_deg"), metavar="DEG",
                   help="1-sigma of the declination applied (deg; a magnetic heading only); default WMM's own "
                        "uncertainty with 'wmm', 0 with a number")
    p.add_argument("--windows", metavar="FILE", help="CSV id,start,end (UTC); default: the target's still periods")
    p.add_argument("--force", action="store_true",
                   help="replace a session folder that boresight import-rosbag wrote (atomically; never another "
                        "folder)")
    p.add_argument("--body-frame", default="base_link", metavar="FRAME",
                   help="tf frame of the body: the IMU attitude is rotated into it by /tf_static or /tf when they "
                        "hold a transform to the IMU's header.frame_id (default base_link)")
    p.add_argument("--ahrs-bias-sigma-deg", type=spec_number(ErrorSpec, "ahrs_bias_sigma_deg"),
                   nargs="+", metavar="DEG",
                   help="AHRS absolute accuracy (1-sigma, deg): one value, or heading pitch roll; default [errors]'s")
    p.add_argument("--pixel-sigma-px", type=spec_number(ErrorSpec, "pixel_sigma_px"), metavar="PX",
                   help="target centre 1-sigma in the image (px)")
    p.add_argument("--errors", metavar="FILE.toml", help="a TOML file with an [errors] table (session.toml's keys); "
                                                        "the options win over it")
    p.add_argument("--skip-corrupt", action="store_true",
                   help="count and skip messages the bag reader cannot decode instead of refusing the import")

    def run(args):
        guard(args, inputs=[args.bag, args.windows, args.errors] + [c[3] for c in args.camera],
              outputs={"OUT": args.out})
        from ..formats.bag_windows import format_windows
        from ..formats.rosbag import import_rosbag
        d = args.declination_deg
        summary = import_rosbag(args.bag, args.out, imu_topic=args.imu, target_fix_topic=args.target_fix,
                                cameras=[tuple(c) for c in args.camera], imu_frame=args.imu_frame,
                                heading_reference=args.heading_reference, declination_deg=d, windows=args.windows,
                                force=args.force, body_frame=args.body_frame,
                                ahrs_bias_sigma_deg=args.ahrs_bias_sigma_deg, pixel_sigma_px=args.pixel_sigma_px,
                                errors_file=args.errors, skip_corrupt=args.skip_corrupt,
                                declination_sigma_deg=args.declination_sigma_deg)
        for note in summary["notes"]:
            print(note)
        print(format_windows(summary))
        print(f"wrote session {args.out}")
    p.set_defaults(func=run)
    return p
