"""The one message a viewer gets 60 times a second — the poses — in viser's wire format.

A viser websocket frame is ``[8 bytes: n] [8 bytes: m] [m bytes: zstd(msgpack)]``
followed by raw binary buffers (none here), little-endian sizes, where the msgpack
document is ``{"messages": [...], "timestampSec": t, "binaryBufferLengths": []}`` and the
client applies all the messages of one frame together (so one frame is one pose of the
system, as inside ``client.atomic()``). It uses ``timestampSec`` (the server's
``time.perf_counter()``) to space the frames it applies as they were sent.

Building viser's message objects, pushing them through its per-client buffer and window
timer, serializing them one by one and the proxy's second hop cost about 0.6 ms of GIL
time per viewer and frame on the machine the benchmark ran on. The hub encodes the frame
itself instead: the message dicts come from viser's own serializer
(:func:`~.viser_backend.pose_messages`), once per scene node, so the wire form is
viser's; each frame only puts the new numbers in. The msgpack goes in a
zstd frame of raw blocks (:func:`zstd_raw`): the format asks for zstd, and compressing
a few hundred bytes is not worth its time. The proxy
(:mod:`lagrangelab.viewer`) sends it to the browser.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import msgspec
import numpy as np

from . import viser_backend

__all__ = ["PoseEncoder", "decode", "payload", "zstd_raw"]


class PoseEncoder:
    """Encodes the pose of a fixed list of scene nodes (positions and orientations) as one
    viser websocket frame, stamped with the nodes' ``owner``
    (:func:`~.viser_backend.scene_owner`), and
    now and then the new points of a line-segments node (the trace)."""

    def __init__(self, paths: Sequence[str], owner: str, trace: str | None = None):
        self.paths, self.owner, self.trace = tuple(paths), owner, trace
        self._position, self._wxyz = [], []
        for path in self.paths:
            position, wxyz = viser_backend.pose_messages(path, owner)
            self._position.append(position)
            self._wxyz.append(wxyz)

    def encode(
        self,
        positions: Sequence[Sequence[float]],
        wxyzs: Sequence[Sequence[float]],
        trace: np.ndarray | None = None,
    ) -> bytes:
        """One frame that sets node ``k`` to ``positions[k]``, ``wxyzs[k]`` (and the trace
        node's points to ``trace``, float32 (K, 2, 3), if given)."""
        messages: list[dict[str, Any]] = []
        for t, v in zip(self._position, positions, strict=True):
            d = t.copy()
            d["position"] = v
            messages.append(d)
        for t, v in zip(self._wxyz, wxyzs, strict=True):
            d = t.copy()
            d["wxyz"] = v
            messages.append(d)
        buffers: list[memoryview] = []
        if trace is not None and self.trace is not None:
            messages.append(
                viser_backend.node_update(self.trace, {"points": trace}, self.owner, buffers)
            )
        inner = msgspec.msgpack.encode(
            {
                "messages": messages,
                "timestampSec": time.perf_counter(),
                "binaryBufferLengths": tuple(b.nbytes for b in buffers),
            }
        )
        packed = zstd_raw(inner)
        parts: list[bytes | memoryview] = [
            len(inner).to_bytes(8, "little"),
            len(packed).to_bytes(8, "little"),
            packed,
        ]
        offset = 16 + len(packed)
        for buf in buffers:  # each buffer 8-byte aligned in the frame, as viser's
            pad = -offset % 8
            parts += [b"\0" * pad, buf]
            offset += pad + buf.nbytes
        return b"".join(parts)


_ZSTD_MAGIC = (0xFD2FB528).to_bytes(4, "little")
_ZSTD_BLOCK = 1 << 17  # the largest block a zstd frame may hold (128 KiB)


def zstd_raw(data: bytes) -> bytes:
    """``data`` as a zstd frame of uncompressed ("raw") blocks (RFC 8878, 3.1).

    Any zstd decoder reads it — the browser's too — and it costs nothing to make:
    compressing a pose of a few hundred bytes took 11 µs and saved 200 bytes.
    Frame header: single segment, 8-byte content size, no checksum, no dictionary.
    """
    out = [_ZSTD_MAGIC, b"\xe0", len(data).to_bytes(8, "little")]
    n = len(data)
    starts = range(0, n, _ZSTD_BLOCK) if n else (0,)
    for start in starts:
        block = data[start : start + _ZSTD_BLOCK]
        last = start + _ZSTD_BLOCK >= n
        out += [((len(block) << 3) | last).to_bytes(3, "little"), block]  # type 0: raw
    return b"".join(out)


def payload(frame: bytes) -> bytes:
    """The msgpack document of one viser frame (b"" if it is not one)."""
    import zstandard

    if len(frame) < 16:
        return b""
    n = int.from_bytes(frame[8:16], "little")
    try:
        return zstandard.ZstdDecompressor().decompress(frame[16 : 16 + n])
    except zstandard.ZstdError:
        return b""


def decode(frame: bytes) -> dict[str, Any]:
    """The document of one viser frame (binary buffers left as placeholders)."""
    return msgspec.msgpack.decode(payload(frame))
