"""Progress on stderr: only for terminals, never with --json, silent for short work."""

from __future__ import annotations

import io
import json

from mapcal.cli import main
from mapcal.progress import TerminalProgress, cli_progress, report


class FakeTTY(io.StringIO):
    def isatty(self) -> bool:
        return True


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_silent_before_the_delay_then_one_redrawn_line():
    out, clock = FakeTTY(), Clock()
    bar = TerminalProgress(out, "mapcal route", delay=2.0, interval=0.5, clock=clock)
    bar("plan", 0.1)
    clock.t = 1.9
    bar("plan", 0.5)
    assert out.getvalue() == ""
    clock.t = 2.1
    bar("simulate", 0.25)
    clock.t = 2.2
    bar("simulate", 0.3)  # within the redraw interval: not drawn
    clock.t = 3.0
    bar("simulate", None)
    text = out.getvalue()
    assert text.count("\r") == 2 and "\n" not in text
    assert "mapcal route: simulate  25.0 %" in text and "mapcal route: simulate (3 s)" in text
    bar.close()
    assert out.getvalue().endswith("\r") and "\n" not in out.getvalue()


def test_no_progress_for_pipes_or_json():
    with cli_progress(stream=io.StringIO()) as progress:
        assert progress is None
    with cli_progress(json_output=True, stream=FakeTTY()) as progress:
        assert progress is None
    with cli_progress(stream=FakeTTY(), delay=0.0) as progress:
        assert isinstance(progress, TerminalProgress)
    report(None, "plan", 0.5)  # a missing callback is fine


def test_report_clips_fractions():
    seen = []
    report(lambda stage, f: seen.append((stage, f)), "plan", 1.7)
    report(lambda stage, f: seen.append((stage, f)), "plan", -1.0)
    assert seen == [("plan", 1.0), ("plan", 0.0)]


def test_route_json_on_a_pipe_has_no_progress(capsys, tmp_path):
    import numpy as np

    from mapcal.gridmap import OccupancyMap, save_map

    g = np.zeros((40, 60), np.int8)
    g[[0, -1], :] = 100
    g[:, [0, -1]] = 100
    save_map(OccupancyMap.from_occupancy_grid(g, 0.05, (0.0, 0.0, 0.0)), tmp_path / "m.yaml")
    code = main(["route", "--map", str(tmp_path / "m.yaml"), "--from", "0.5,0.5", "--to", "2.0,1.2",
                 "--simulate", "--json"])
    out, err = capsys.readouterr()
    assert code == 0 and err == ""
    assert json.loads(out)["simulation"]["arrived"]
