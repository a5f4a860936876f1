"""Native decoders' stderr is silenced per process, not per thread: overlapping decodes restore fd 2.

``mapcal vlp`` decodes frames in several threads; each used to save and
restore file descriptor 2 on its own, so an overlap left stderr on /dev/null
and the command's one error line never appeared (exit 2, nothing printed).
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import threading

from mapcal.imageio import _native_stderr_silenced


def test_overlapping_silencing_in_threads_restores_stderr() -> None:
    before = os.fstat(2)
    inside = threading.Barrier(4)
    leave = [threading.Event() for _ in range(4)]
    seen: list[bool] = []

    def decode(i: int) -> None:
        with _native_stderr_silenced():
            inside.wait(timeout=10)
            seen.append(os.path.samestat(os.fstat(2), os.stat(os.devnull)))
            leave[i].wait(timeout=10)

    threads = [threading.Thread(target=decode, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for i in (2, 0, 3, 1):  # leave one by one, in another order than they came
        leave[i].set()
        threads[i].join(timeout=10)
    assert seen == [True] * 4
    assert os.path.samestat(os.fstat(2), before)


def test_vlp_error_line_is_printed_with_several_workers(tmp_path) -> None:
    """End to end: a frame-decoding command that fails after threaded decoding still says why."""
    script = textwrap.dedent("""
        import sys, threading
        from mapcal.imageio import _native_stderr_silenced
        def work():
            for _ in range(200):
                with _native_stderr_silenced():
                    pass
        ts = [threading.Thread(target=work) for _ in range(4)]
        [t.start() for t in ts]
        [t.join() for t in ts]
        print("error: the line a user must see", file=sys.stderr)
    """)
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path)
    assert run.stderr.strip() == "error: the line a user must see"
