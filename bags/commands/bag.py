"""``dtwm bag``: convert an EgoTouch episode to a rosbag2 bag and print what was written.

    dtwm bag --episode <root>/<Scene>/<task>/<YYYYMMDD_HHMMSS_mmm> --out episode_bag
    dtwm bag --episode DIR --out BAG --storage sqlite3 --compression zstd
    dtwm bag --episode DIR --out BAG --allow-repairs   # write a repaired episode
    dtwm bag --episode DIR --out BAG --camera-format jpeg   # camera as CompressedImage

An episode whose grids or timestamps the reader had to repair is refused (exit 2, the
defects listed) unless ``--allow-repairs``; the summary lists every note.

The bag plays with ``ros2 bag play BAG`` or ``ros2 run dtwm_ros replay BAG``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def configure_parser(parser: argparse.ArgumentParser) -> None:
    from dtwm_bags.convert import CAMERA_FORMATS, COMPRESSIONS, STORAGES

    parser.add_argument("--episode", required=True, type=Path, metavar="DIR",
                        help="episode folder <root>/<Scene>/<task>/<YYYYMMDD_HHMMSS_mmm>")
    parser.add_argument("--out", required=True, type=Path, metavar="BAG",
                        help="bag directory to create (must not exist)")
    parser.add_argument("--storage", choices=STORAGES, default="mcap",
                        help="rosbag2 storage plugin (default: mcap, as ros2 bag record on Jazzy)")
    parser.add_argument("--compression", choices=COMPRESSIONS, default="none",
                        help="zstd: mcap chunk / sqlite3 per-message compression (lossless)")
    parser.add_argument("--camera-format", choices=CAMERA_FORMATS, default="raw",
                        help="raw: sensor_msgs/Image on /camera/image_raw (lossless); jpeg/png: "
                             "sensor_msgs/CompressedImage on /camera/image_raw/compressed (for "
                             "the predictor's camera_transport:=compressed)")
    parser.add_argument("--allow-repairs", action="store_true",
                        help="write an episode the reader had to repair (grid values outside "
                             "[0, 1] or non-finite, timestamps not increasing or jumping; "
                             "timestamps are then regularised); without it such an episode is "
                             "refused. The notes are printed either way")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from dtwm_bags.convert import convert_episode
    from dtwm_bags.reader import BagError
    from dtwm_data.episode import EpisodeError

    try:
        summary = convert_episode(
            args.episode, args.out, storage=args.storage, compression=args.compression,
            progress=not args.no_progress and sys.stderr.isatty(),
            allow_repairs=args.allow_repairs, camera_format=args.camera_format,
        )
    except (EpisodeError, BagError) as exc:
        print(f"dtwm bag: error: {exc}", file=sys.stderr)
        return 2
    print(summary.format())
    return 0
