"""fluidbench.bench.framing: length-prefixed pickled messages over a pipe, whole or split anywhere."""

from __future__ import annotations

import os
import threading

import numpy as np

from fluidbench.bench.framing import frames, receive, send


def test_messages_cross_a_pipe_in_order_and_eof_is_none():
    big = np.arange(20_000.0)  # 160 kB: more than a pipe holds, so it is written and read in pieces
    messages = [("row", {"a": 1}), ("phase", "solve", {"setup_s": 0.5}), big]
    r, w = os.pipe()

    def writer() -> None:
        for message in messages:
            send(w, message)
        os.close(w)  # EOF

    thread = threading.Thread(target=writer)
    thread.start()
    try:
        got = [receive(r) for _ in messages]
        assert got[:2] == messages[:2] and np.array_equal(got[2], big)
        assert receive(r) is None
    finally:
        thread.join()
        os.close(r)


def test_frames_yields_only_complete_messages_and_keeps_the_rest():
    r, w = os.pipe()
    try:
        send(w, "first")
        send(w, {"second": [1, 2, 3]})
        data = os.read(r, 1 << 16)
    finally:
        os.close(r)
        os.close(w)
    for cut in range(len(data) + 1):  # the bytes arrive split at every possible point
        buffer = bytearray(data[:cut])
        out = list(frames(buffer))
        buffer += data[cut:]
        out += list(frames(buffer))
        assert out == ["first", {"second": [1, 2, 3]}] and not buffer
