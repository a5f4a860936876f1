"""``mapcal formats``: print docs/formats.md, the description of every file mapcal reads and writes."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``formats`` sub-command."""
    p = subparsers.add_parser(
        "formats", help="print the input and output file formats (docs/formats.md)",
        description="Print docs/formats.md (shipped with mapcal): conventions and frames, map_server "
                    "maps, layout.yaml, VLP CSV, SLAM poses, calibration output, labels.yaml.")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the shipped docs/formats.md."""
    from mapcal.demo_data import docs_text

    print(docs_text("formats.md"), end="")
    return 0
