"""Resource test set of issue 10: each former blow-up, run in a subprocess, with its peak memory.

Not a timed test: it prints, per case, the exit status, the wall time and the
peak resident memory of the child (``VmHWM`` of ``/proc/self/status``, read by a
small launcher at exit: unlike ``ru_maxrss`` it does not count the parent's
memory inherited before ``exec``), and for the big steps that are allowed to
run, the memory mapcal estimated up front. A
case passes when it is refused (exit 2, one ``error:`` line) within a few
seconds and a few hundred MB, or completes within its estimate.

Run:  python -P benchmarks/resources.py [--big]    (--big adds the 4000^2 A*/Dijkstra
      and 400-megapixel cases, which need about 8 GB of memory and a few minutes)
"""

from __future__ import annotations

import argparse
import os
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

#: Runs ``-m MODULE ARGS`` or ``-c CODE ARGS`` and writes the peak memory (VmHWM, kB) at exit.
LAUNCHER = """
import atexit, os, runpy, sys
def _report():
    with open("/proc/self/status") as fh:
        hwm = next(line.split()[1] for line in fh if line.startswith("VmHWM:"))
    with open(os.environ["MAPCAL_BENCH_HWM"], "w") as out:
        out.write(hwm)
atexit.register(_report)
mode, target, *rest = sys.argv[1:]
if mode == "-m":
    sys.argv = [target, *rest]
    runpy.run_module(target, run_name="__main__", alter_sys=True)
else:
    sys.argv = ["-c", *rest]
    exec(compile(target, "<benchmark>", "exec"), {"__name__": "__main__"})
"""
PY = [sys.executable, "-P", "LAUNCHER"]
MAPCAL = [*PY, "-m", "mapcal"]
MAP_YAML = ("image: {img}\nresolution: {res}\norigin: [0, 0, 0]\nnegate: 0\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.196\n")


@dataclass
class Case:
    """One former blow-up: how to build its inputs and the command that used to blow up."""

    name: str
    build: Callable[[Path], list[str]]
    expect: str = "refused"                      # or "completed"
    estimate_mb: float | None = None
    stdin: Callable[[Path], Path] | None = None
    env: dict[str, str] = field(default_factory=dict)
    big: bool = False


def _map(d: Path, img: np.ndarray, res: float = 0.05, name: str = "m") -> Path:
    d.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(d / f"{name}.png"), img)
    (d / f"{name}.yaml").write_text(MAP_YAML.format(img=f"{name}.png", res=f"{res:.10f}".rstrip("0")))
    return d / f"{name}.yaml"


def _room(n: int) -> np.ndarray:
    img = np.full((n, n), 254, np.uint8)
    img[[0, -1], :] = 0
    img[:, [0, -1]] = 0
    img[n // 2, : 3 * n // 4] = 0
    return img


def alias_bomb(d: Path) -> list[str]:
    lines = ["image: m.png", 'a0: &a0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    lines += [f"a{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 9)]
    (d / "in").mkdir()
    (d / "in" / "m.yaml").write_text("\n".join(lines) + "\n")
    return [*MAPCAL, "info", str(d / "in" / "m.yaml")]


def tiff_bomb(d: Path) -> list[str]:
    """A 4.5 MB TIFF announcing 60000 x 60000 pixels (7.1 GB when OpenCV decodes it)."""
    entries = [(256, 4, 1, 60000), (257, 4, 1, 60000), (258, 3, 1, 8), (259, 3, 1, 1),
               (262, 3, 1, 1), (273, 4, 1, 256), (278, 4, 1, 60000), (279, 4, 1, 4_500_000)]
    ifd = struct.pack("<H", len(entries)) + b"".join(struct.pack("<HHII", *e) for e in entries)
    data = b"II*\x00" + struct.pack("<I", 8) + ifd + b"\x00" * 4
    (d / "in").mkdir()
    (d / "in" / "m.tif").write_bytes(data.ljust(256, b"\x00") + b"\xfe" * 4_500_000)
    (d / "in" / "m.yaml").write_text(MAP_YAML.format(img="m.tif", res=0.05))
    return [*MAPCAL, "info", str(d / "in" / "m.yaml")]


def late_jpeg(d: Path) -> list[str]:
    """A JPEG whose frame header (announcing 30000 x 30000) lies after 128 KiB of APP segments."""
    _, buf = cv2.imencode(".jpg", np.full((64, 64), 200, np.uint8))
    data = bytearray(buf.tobytes())
    i = 2
    while data[i + 1] not in (0xC0, 0xC2):
        i += 2 + struct.unpack(">H", data[i + 2:i + 4])[0]
    data[i + 5:i + 9] = struct.pack(">HH", 30000, 30000)
    app = b"\xff\xe1" + struct.pack(">H", 65535) + b"\x00" * 65533
    (d / "in").mkdir()
    (d / "in" / "m.jpg").write_bytes(bytes(data[:2]) + app + app + bytes(data[2:]))
    (d / "in" / "m.yaml").write_text(MAP_YAML.format(img="m.jpg", res=0.05))
    return [*MAPCAL, "info", str(d / "in" / "m.yaml")]


def vlp_10m(d: Path) -> list[str]:
    """10 M VLP rows (about 240 MB, under the 256 MiB stream limit), parsed into arrays."""
    rows = 10_000_000
    t = np.arange(rows) * 0.01
    with open(d / "vlp.csv", "w") as fh:
        fh.write("t,landmark_id,x,y\n")
        for k in range(0, rows, 1_000_000):
            block = np.column_stack([t[k:k + 1_000_000], np.arange(k, min(k + 1_000_000, rows)) % 90,
                                     np.full(min(1_000_000, rows - k), 1.25),
                                     np.full(min(1_000_000, rows - k), 2.5)])
            np.savetxt(fh, block, fmt=["%.2f", "%d", "%.3f", "%.3f"], delimiter=",")
    code = ("from mapcal.keypoints import read_vlp_csv; import sys; v = read_vlp_csv(sys.argv[1]); "
            "print(len(v.t), 'rows')")
    return [*PY, "-c", code, str(d / "vlp.csv")]


def navigate_long_line(d: Path) -> list[str]:
    _map(d / "in", _room(60))
    (d / "in" / "labels.yaml").write_text("labels:\n  - {id: A, pose: [1.0, 1.0]}\n")
    return [*MAPCAL, "navigate", "--map", str(d / "in" / "m.yaml"), "--labels",
            str(d / "in" / "labels.yaml"), "--from", "0.5,0.5"]


def long_line_stdin(d: Path) -> Path:
    p = d / "stdin.txt"
    with open(p, "wb") as fh:
        fh.writelines(b"a" * (1 << 20) for _ in range(500))   # one 500 MB line
        fh.write(b"\nA\nq\n")
    return p


def fine_resolution(d: Path) -> list[str]:
    """A map at resolution 1e-5 m (the inflation table was 22.5 GiB)."""
    y = _map(d / "in", _room(200), res=1e-5)
    return [*MAPCAL, "route", "--map", str(y), "--from", "0.0002,0.0002", "--to", "0.0018,0.0018"]


def inflation_1000(d: Path) -> list[str]:
    y = _map(d / "in", _room(100))
    return [*MAPCAL, "export", str(y), "--format", "ros1", "--inflation-radius", "1000",
            "--out", str(d / "out")]


def synth_fine_plan(d: Path) -> list[str]:
    return [*MAPCAL, "synth", "--plan-resolution", "0.001", "--out", str(d / "scn")]


def prm_budget(d: Path) -> list[str]:
    y = _map(d / "in", _room(200))
    return [*MAPCAL, "route", "--map", str(y), "--from", "1,1", "--to", "8,8", "--planner", "prm",
            "--time-budget", "1e6"]


def prm_max_budget(d: Path) -> list[str]:
    y = _map(d / "in", _room(200))
    return [*MAPCAL, "route", "--map", str(y), "--from", "1,1", "--to", "8,8", "--planner", "prm",
            "--time-budget", "10"]


def geojson_25000(d: Path) -> list[str]:
    y = _map(d / "in", _room(300))
    body = "".join(f"  - {{id: L{i}, pose: [{1 + (i % 100) * 0.1:.1f}, {1 + (i // 100) * 0.05:.2f}]}}\n"
                   for i in range(25_000))
    (d / "in" / "labels.yaml").write_text("labels:\n" + body)
    return [*MAPCAL, "export", str(y), "--format", "geojson", "--labels", str(d / "in" / "labels.yaml"),
            "--out", str(d / "out")]


def force_onto_inputs(d: Path) -> list[str]:
    y = _map(d / "in", _room(60))
    return [*MAPCAL, "route", "--map", str(y), "--from", "0.5,0.5", "--to", "2,2", "--out",
            str(d / "in"), "--force"]


def planner_4000(planner: str) -> Callable[[Path], list[str]]:
    def build(d: Path) -> list[str]:
        y = _map(d / "in", _room(4000))
        return [*MAPCAL, "route", "--map", str(y), "--from", "1,1", "--to", "198,198",
                "--planner", planner]
    return build


def map_400mp(d: Path) -> list[str]:
    img = np.full((20000, 20000), 254, np.uint8)
    img[::500, :] = 0
    y = _map(d / "in", img)
    return [*MAPCAL, "info", str(y)]


def route_400mp(d: Path) -> list[str]:
    img = np.full((20000, 20000), 254, np.uint8)
    img[::500, :] = 0
    y = _map(d / "in", img)
    return [*MAPCAL, "route", "--map", str(y), "--from", "1,1", "--to", "900,10"]


CASES = [
    Case("YAML alias bomb (355 bytes)", alias_bomb),
    Case("TIFF announcing 60000^2 px (4.5 MB file)", tiff_bomb),
    Case("JPEG with frame header after 128 KiB", late_jpeg),
    Case("10 M-row VLP CSV (240 MB)", vlp_10m, expect="completed"),
    Case("navigate: one 500 MB line", navigate_long_line, expect="completed", stdin=long_line_stdin),
    Case("map resolution 1e-5 m (inflation table; the robot fits nowhere)", fine_resolution),
    Case("export --inflation-radius 1000", inflation_1000),
    Case("synth --plan-resolution 0.001", synth_fine_plan),
    Case("prm --time-budget 1e6", prm_budget),
    Case("prm --time-budget 10 (a long allowed budget)", prm_max_budget, expect="completed"),
    Case("GeoJSON export of 25000 labels", geojson_25000),
    Case("route --out <input folder> --force", force_onto_inputs),
    Case("Dijkstra on 4000^2", planner_4000("dijkstra"), expect="completed",
         estimate_mb=4000 * 4000 * 40 / 2**20, big=True),
    Case("A* on 4000^2", planner_4000("astar"), expect="completed",
         estimate_mb=4000 * 4000 * 380 / 2**20, big=True),
    Case("info on a 400 MP map", map_400mp, expect="completed",
         estimate_mb=400e6 * 12 / 2**20, big=True),
    Case("route on a 400 MP map", route_400mp, big=True),
]


def run_case(case: Case, root: Path) -> tuple[int, float, float, str]:
    """Exit status, wall seconds, peak RSS (MB) and the last stderr line of one case."""
    d = Path(tempfile.mkdtemp(dir=root))
    (d / "launcher.py").write_text(LAUNCHER)
    argv = [str(d / "launcher.py") if a == "LAUNCHER" else a for a in case.build(d)]
    hwm = d / "hwm.txt"
    stdin_path = case.stdin(d) if case.stdin is not None else Path(os.devnull)
    t0 = time.perf_counter()
    with open(stdin_path, "rb") as stdin:
        proc = subprocess.Popen(argv, stdin=stdin, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE,
                                env={**os.environ, **case.env, "MAPCAL_BENCH_HWM": str(hwm)})
        _, err = proc.communicate()
    wall = time.perf_counter() - t0
    peak_mb = int(hwm.read_text()) / 1024 if hwm.exists() else float("nan")
    lines = err.decode(errors="replace").strip().splitlines()
    return proc.returncode, wall, peak_mb, (lines[-1] if lines else "")[:150]


def main() -> int:
    """Run the cases and print one line each; exit 1 when a case misses its bound."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--big", action="store_true", help="also run the cases needing ~8 GB")
    ap.add_argument("--only", metavar="TEXT", help="run only the cases whose name contains TEXT")
    args = ap.parse_args()
    bad = 0
    with tempfile.TemporaryDirectory(prefix="mapcal-resources-") as tmp:
        print(f"{'case':46} {'expect':9} {'exit':>4} {'time s':>7} {'peak MB':>8} {'est. MB':>8}  verdict")
        for case in CASES:
            if (case.big and not args.big) or (args.only and args.only not in case.name):
                continue
            code, wall, peak, last = run_case(case, Path(tmp))
            if case.expect == "refused":
                ok = code == 2 and wall < 10 and peak < 500
            else:
                ok = code == 0 and (case.estimate_mb is None or peak <= case.estimate_mb)
            bad += not ok
            est = f"{case.estimate_mb:8.0f}" if case.estimate_mb else f"{'':8}"
            print(f"{case.name:46} {case.expect:9} {code:4d} {wall:7.1f} {peak:8.0f} {est}  "
                  f"{'ok' if ok else 'MISSED'}", flush=True)
            if last:
                print(f"{'':48}{last}", flush=True)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
