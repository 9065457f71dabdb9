"""Framed messages between the caller, its worker servers and their run processes: a pickled object preceded by its
length (8 bytes, little-endian), over pipes (fluidbench.bench.worker, fluidbench.bench.executor)."""

from __future__ import annotations

import os
import pickle
import struct
from collections.abc import Iterator
from typing import Any

_HEADER = struct.Struct("<Q")


def write_all(fd: int, data: bytes) -> None:
    """Write all of data to fd (os.write may write less)."""
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def send(fd: int, obj: Any) -> None:
    """Write obj to fd as one framed message (blocking)."""
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    write_all(fd, _HEADER.pack(len(data)) + data)


def _read_exact(fd: int, n: int) -> bytes | None:
    chunks, got = [], 0
    while got < n:
        chunk = os.read(fd, n - got)
        if not chunk:
            return None
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


def receive(fd: int) -> Any:
    """One framed message from fd (blocking); None at EOF."""
    header = _read_exact(fd, _HEADER.size)
    if header is None:
        return None
    data = _read_exact(fd, _HEADER.unpack(header)[0])
    return None if data is None else pickle.loads(data)


def frames(buffer: bytearray) -> Iterator[Any]:
    """Complete framed messages at the front of buffer (consumed)."""
    while len(buffer) >= _HEADER.size:
        n = _HEADER.unpack_from(buffer)[0]
        if len(buffer) < _HEADER.size + n:
            return
        data = bytes(buffer[_HEADER.size: _HEADER.size + n])
        del buffer[: _HEADER.size + n]
        yield pickle.loads(data)
