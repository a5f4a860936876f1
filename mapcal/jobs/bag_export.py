"""``mapcal bag-export``: a bag's SLAM (and VLP) stream as ``slam.tum`` / ``vlp.csv`` (DESIGN 4.8)."""

from __future__ import annotations

from pathlib import Path

from mapcal.atomic import atomic_output_dir, atomic_write_bytes
from mapcal.bags.export import tum_bytes, vlp_csv_bytes
from mapcal.bags.streams import (
    BagStreamOptions,
    BagStreams,
    landmark_positions,
    read_bag_streams,
)
from mapcal.jobs.calibration import check_inputs_and_out
from mapcal.layout import load_layout


def export_bag(bag: Path, out: Path, options: BagStreamOptions, *, layout_path: Path | None = None,
               force: bool = False) -> tuple[BagStreams, list[Path]]:
    """Read a bag's streams exactly as ``calibrate --bag`` would and write them into ``out``.

    ``slam.tum`` always; ``vlp.csv`` when a VLP topic is named or found and
    its landmark ids can be read: a position-only VLP type needs
    ``layout_path`` (landmarks with world coordinates), a custom type
    ``options.vlp_fields``. Without them only ``slam.tum`` is written and
    ``BagStreams.vlp_skipped`` says why.

    Returns
    -------
    (BagStreams, list of Path)
        The streams and the files written.
    """
    inputs = {"BAG": bag, **({"--layout": layout_path} if layout_path else {})}
    target = check_inputs_and_out(out, force, inputs)  # also: not inside a ROS 2 bag folder
    landmarks = landmark_positions(load_layout(layout_path).landmarks) if layout_path else None
    streams = read_bag_streams(bag, options, landmarks=landmarks, vlp="optional")
    files: list[Path] = []
    with atomic_output_dir(target) as tmp:
        assert streams.slam is not None
        atomic_write_bytes(tmp / "slam.tum", tum_bytes(streams.slam, streams.slam_source))
        files.append(Path(out) / "slam.tum")
        if streams.vlp is not None:
            atomic_write_bytes(tmp / "vlp.csv", vlp_csv_bytes(streams.vlp))
            files.append(Path(out) / "vlp.csv")
    return streams, files
