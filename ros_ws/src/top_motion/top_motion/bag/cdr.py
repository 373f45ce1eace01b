"""A fast CDR decoder for ``top_msgs/msg/MotionFrame``, the hot path of reading a motion bag (no rclpy)."""

from __future__ import annotations

import struct

import numpy as np

_U32 = struct.Struct("<I")
_F64 = struct.Struct("<d")


class FastFrameParser:
    """CDR (little endian) decoder specialised for MotionFrame, ~10x faster than the generic one.

    NOTE: it relies on the field order of MotionFrame.msg; any surprise (big endian, a length
    that runs past the end, bytes left over) makes ``parse`` return None and the caller falls
    back to the rosbags deserializer. A test checks both agree. Joint-name blocks repeat from
    frame to frame, so their decoded tuple is cached by their bytes.
    """

    def __init__(self):
        self._names_raw = b""
        self._names: tuple[str, ...] = ()

    def parse(self, data: bytes):
        try:
            return self._parse(memoryview(data))
        except (struct.error, ValueError, IndexError, UnicodeDecodeError):
            return None

    def _parse(self, buf):
        if bytes(buf[:2]) != b"\x00\x01":  # CDR_LE encapsulation
            return None
        b = buf[4:]  # offsets (and alignment) count from after the encapsulation header
        size = len(b)

        def string(o):
            o = (o + 3) & ~3
            (n,) = _U32.unpack_from(b, o)
            end = o + 4 + n
            if n < 1 or end > size:
                raise ValueError("string runs past the end")
            return bytes(b[o + 4 : end - 1]).decode(), end

        _, o = string(8)  # after the stamp (int32 sec, uint32 nanosec): frame_id
        source_id, o = string(o)
        o = (o + 3) & ~3
        (frame_index,) = _U32.unpack_from(b, o)
        o = (o + 4 + 7) & ~7
        (source_time,) = _F64.unpack_from(b, o)
        live, last = bool(b[o + 8]), bool(b[o + 9])
        start = (o + 10 + 3) & ~3
        known = len(self._names_raw)
        if known and bytes(b[start : start + known]) == self._names_raw:
            o = start + known
        else:
            (count,) = _U32.unpack_from(b, start)
            names, o = [], start + 4
            for _ in range(count):
                name, o = string(o)
                names.append(name)
            self._names_raw, self._names = bytes(b[start:o]), tuple(names)
        arrays = []
        for _ in range(2):
            o = (o + 3) & ~3
            (n,) = _U32.unpack_from(b, o)
            o = ((o + 4 + 7) & ~7) if n else o + 4
            if o + 8 * n > size:
                raise ValueError("array runs past the end")
            arrays.append(np.frombuffer(b, dtype="<f8", count=n, offset=o).astype(np.float64))
            o += 8 * n
        o = (o + 7) & ~7
        if o + 72 != size:
            raise ValueError("bytes left over")
        tail = np.frombuffer(b, dtype="<f8", count=9, offset=o).astype(np.float64)
        return source_id, frame_index, source_time, live, last, self._names, arrays[0], arrays[1], tail[:6], tail[6:]
