"""The recorder's queue on the Worker primitive: refuses frames when full without blocking,
never refuses control items, runs everything in order and survives a failing write."""

from __future__ import annotations

import threading
import time

from app.write_queue import WriteQueue


def test_full_queue_refuses_frames_at_once_but_keeps_control_items_in_order():
    gate, taken = threading.Event(), threading.Event()
    done: list = []

    def handle(item) -> None:
        taken.set()
        gate.wait(5.0)
        done.append(item)

    queue = WriteQueue(handle, lambda exc: None, max_frames=2, name="test-queue")
    queue.offer("f0")  # taken by the worker, which waits on the gate
    assert taken.wait(5.0), "the worker never took the first frame"
    assert queue.offer("f1") and queue.offer("f2")
    t = time.perf_counter()
    assert not queue.offer("f3")  # full: refused, not waited for
    # waiting would last until the worker's 5 s gate opens; a refusal is immediate, even
    # for a thread a busy machine descheduled a while
    assert time.perf_counter() - t < 1.0
    queue.control("save")  # control items are never refused
    assert queue.waiting_frames == 2
    gate.set()
    assert queue.drain(5.0)
    assert done == ["f0", "f1", "f2", "save"]
    queue.close(5.0)
    assert not queue.offer("late")


def test_a_failing_item_is_reported_and_the_queue_goes_on():
    errors: list[Exception] = []
    done: list = []

    def handle(item) -> None:
        if item == "bad":
            raise OSError("disk full")
        done.append(item)

    queue = WriteQueue(handle, errors.append, name="test-queue")
    for item in ("a", "bad", "b"):
        queue.offer(item)
    assert queue.drain(5.0)
    assert done == ["a", "b"]
    assert [str(e) for e in errors] == ["disk full"]
    queue.close(5.0)
    assert not any(t.name == "test-queue" for t in threading.enumerate())
