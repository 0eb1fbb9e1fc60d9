"""``app.worker.join_the_rest``: what ``handsfree serve`` waits for before it leaves."""

from __future__ import annotations

import threading
import time

from app.worker import join_the_rest


def test_a_late_thread_is_waited_for_and_a_stuck_one_named() -> None:
    release = threading.Event()
    late = threading.Thread(target=time.sleep, args=(0.3,), name="late", daemon=True)
    stuck = threading.Thread(target=release.wait, name="stuck", daemon=True)
    late.start()
    stuck.start()
    try:
        start_s = time.monotonic()
        left = join_the_rest(1.0)
        waited_s = time.monotonic() - start_s
        assert "stuck" in left and "late" not in left and not late.is_alive()
        assert 0.9 <= waited_s < 5.0, waited_s     # the whole timeout, not one per thread
    finally:
        release.set()
        stuck.join(5.0)
    assert "stuck" not in join_the_rest(0.2)  # (the suite's own daemon threads may stay)
