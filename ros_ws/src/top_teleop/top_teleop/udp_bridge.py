"""UDP JSON bridge for live pose apps (phone/VR/vision trackers), without rclpy.

One datagram = one pose, a UTF-8 JSON object::

    {"names": ["left_shoulder", "left_elbow", ...],      # required, SMPL-style names/aliases
     "positions": [[x, y, z], ...],                     # required, m, operator frame
     "orientations": [[x, y, z, w], ...],               # optional, zeros = unknown
     "confidence": [c, ...],                            # optional, each in [0, 1]
     "time": 12.345,                                    # optional, s on the app's clock
     "frame": "operator",                               # optional, must be "operator"
     "session": "phone-1"}                              # optional, the sender's stream id

Frame: top_teleop.keypoints (pelvis origin, x forward, y left, z up). Unknown keys are
rejected (a typo should not silently drop data).

Safety: bound to 127.0.0.1 unless told otherwise. Every datagram is checked in this order and
rejected with a counted reason, never an exception: ``rate_limited`` (token bucket of
``max_rate`` datagrams/s, refilled by the datagrams' own arrival times as the kernel stamped them,
so a reader that polls late never turns a steady stream into a burst), ``oversized`` (more than
``max_datagram`` bytes), ``not_utf8``, ``malformed_json``, ``schema`` (not the layout above), keypoint errors from
``make_pose`` (``unknown_keypoint``, ``missing_keypoint``, ``non_finite``, ``out_of_range``,
...), and ``out_of_order`` (a ``time`` older than the last accepted one, by less than
``restart_gap``). A source with no accepted pose for ``stale_timeout`` s is stale and holds its
last pose.

A sender that starts over is a new operator stream, not a stream of late datagrams: a ``time``
more than ``restart_gap`` s older than the last accepted one (an app restarted, its clock at 0
again), or a ``session`` different from the one seen so far. The bridge accepts the pose,
counts ``restarts`` and bumps the samples' ``stream``; the teleop session then ends the current
clip and starts a new one (recalibrating when asked to).
"""

from __future__ import annotations

import json
import math
import socket
import struct
import sys
import time
from collections import Counter
from dataclasses import dataclass

from top_core.config import check_range
from top_core.errors import ConfigError
from top_teleop.keypoints import REQUIRED, KeypointError, Pose, make_pose
from top_teleop.sources import LatestPose, PoseSample

# Linux's SO_TIMESTAMPNS (asm-generic/socket.h; Python's socket module does not name it): the
# kernel stamps each datagram's arrival, delivered as a struct timespec in ancillary data
SO_TIMESTAMPNS = 35 if sys.platform.startswith("linux") else None
SCHEMA_KEYS = ("names", "positions", "orientations", "confidence", "time", "frame", "session")
DEFAULT_PORT = 9870
UDP_MAX = 65507


@dataclass(frozen=True)
class UdpBridgeConfig:
    host: str = "127.0.0.1"  # bind address; "0.0.0.0" exposes the bridge to the network
    port: int = DEFAULT_PORT  # 0: any free port (tests)
    max_datagram: int = 16384  # bytes
    max_rate: float = 200.0  # accepted datagrams per second (token bucket)
    burst: int = 5  # datagrams the bucket holds
    stale_timeout: float = 0.5  # s without an accepted pose -> stale
    max_per_poll: int = 256  # datagrams read per poll, so that a flood cannot stall the caller
    ignore_unknown: bool = False  # drop unknown keypoint names instead of rejecting the pose
    restart_gap: float = 1.0  # s: a time this much older than the last starts a new stream

    def __post_init__(self):
        check_range("port", self.port, 0, 65535)
        check_range("max_datagram", self.max_datagram, 64, UDP_MAX)
        check_range("max_rate", self.max_rate, 1.0, 10000.0)
        check_range("burst", self.burst, 1, 10000)
        check_range("stale_timeout", self.stale_timeout, 0.001, 60.0)
        check_range("max_per_poll", self.max_per_poll, 1, 100000)
        check_range("restart_gap", self.restart_gap, 0.0, 1e6)


def parse_datagram(
    data: bytes, max_datagram: int = UDP_MAX, *, ignore_unknown: bool = False, required=REQUIRED
) -> Pose:
    """Bytes -> validated Pose; raises KeypointError with a ``reason`` code."""
    return parse_datagram_session(data, max_datagram, ignore_unknown=ignore_unknown, required=required)[0]


def parse_datagram_session(
    data: bytes, max_datagram: int = UDP_MAX, *, ignore_unknown: bool = False, required=REQUIRED
) -> tuple[Pose, str | None]:
    """Bytes -> (validated Pose, the datagram's ``session`` or None); KeypointError as above."""
    if len(data) > max_datagram:
        raise KeypointError("oversized", f"datagram of more than {max_datagram} bytes (max_datagram)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise KeypointError("not_utf8", f"datagram is not UTF-8 ({e.reason} at byte {e.start})") from None
    try:
        obj = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as e:
        raise KeypointError("malformed_json", f"datagram is not valid JSON: {e}") from None
    if not isinstance(obj, dict):
        raise KeypointError(
            "schema", f"datagram must be a JSON object with keys {list(SCHEMA_KEYS)}, got {type(obj).__name__}"
        )
    unknown = sorted(set(obj) - set(SCHEMA_KEYS))
    if unknown:
        raise KeypointError("schema", f"unknown key(s) {unknown}; valid keys: {list(SCHEMA_KEYS)}")
    for key in ("names", "positions"):
        if key not in obj:
            raise KeypointError("schema", f"missing key {key!r} (required: names, positions)")
    names = obj["names"]
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise KeypointError("schema", "'names' must be a list of strings")
    arrays = {}
    for key, width in (("positions", 3), ("orientations", 4)):
        v = obj.get(key, [])
        if not isinstance(v, list) or not all(
            isinstance(p, list) and len(p) == width and all(_is_number(x) for x in p) for p in v
        ):
            raise KeypointError("schema", f"{key!r} must be a list of [{', '.join('xyzw'[:width])}] number lists")
        arrays[key] = v
    conf = obj.get("confidence", [])
    if not isinstance(conf, list) or not all(_is_number(c) for c in conf):
        raise KeypointError("schema", "'confidence' must be a list of numbers")
    t = obj.get("time", 0.0)
    if not _is_number(t):
        raise KeypointError("schema", f"'time' must be a number (s), got {t!r}")
    if obj.get("frame", "operator") != "operator":
        raise KeypointError(
            "schema",
            f"'frame' is {obj['frame']!r}; only 'operator' (pelvis origin, x forward, y left, z up) is supported",
        )
    session = obj.get("session")
    if session is not None and not isinstance(session, str):
        raise KeypointError("schema", f"'session' must be a string, got {session!r}")
    pose = make_pose(
        names,
        arrays["positions"],
        arrays["orientations"] or None,
        conf or None,
        float(t),
        required=required,
        ignore_unknown=ignore_unknown,
    )
    return pose, session


def _is_number(x) -> bool:
    # NOTE: json turns NaN/Infinity literals into floats; they pass here and fail in make_pose as
    # non_finite, which is the clearer message.
    return isinstance(x, (int, float)) and not isinstance(x, bool)


class UdpPoseBridge:
    """Non-blocking UDP receiver; ``poll(now)`` drains the socket and returns the newest pose."""

    def __init__(self, config: UdpBridgeConfig | None = None):
        self.config = cfg = config or UdpBridgeConfig()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind((cfg.host, cfg.port))
        except OSError as e:
            self.sock.close()
            raise ConfigError(
                f"UDP bridge cannot bind {cfg.host}:{cfg.port}: {e.strerror}; "
                "choose another port (`top teleop --port N`, or the teleop node's udp_port parameter) "
                "or stop the other listener"
            ) from None
        self.sock.setblocking(False)
        # the kernel's receive time of each datagram (Linux: SO_TIMESTAMPNS), for the rate limit
        self._stamped = False
        if SO_TIMESTAMPNS is not None:
            try:
                self.sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
                self._stamped = True
            except OSError:  # a kernel without it: the rate limit counts by the reader's clock
                pass
        self.latest = LatestPose(cfg.stale_timeout)
        self.accepted = 0
        self.rejected: Counter[str] = Counter()
        self.last_error = ""
        self.errors: list[tuple[str, str]] = []  # (reason, detail) since the last take_errors()
        self._tokens = float(cfg.burst)
        self._refill_at: float | None = None
        self._last_time = -math.inf
        self._session: str | None = None
        self.stream = 0  # operator streams after the first (a restarted sender)

    @property
    def address(self) -> tuple[str, int]:
        return self.sock.getsockname()

    def _take_token(self, now: float) -> bool:
        if self._refill_at is not None:  # a clock stepping back refills nothing
            refill = max(now - self._refill_at, 0.0) * self.config.max_rate
            self._tokens = min(float(self.config.burst), self._tokens + refill)
        self._refill_at = now
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            return True
        return False

    def _reject(self, reason: str, detail: str) -> None:
        self.rejected[reason] += 1
        self.last_error = f"{reason}: {detail}"
        if len(self.errors) < 1000:
            self.errors.append((reason, detail))

    def handle(self, data: bytes, now: float, arrival: float | None = None) -> Pose | None:
        """Check one datagram (rate, size, schema) and keep it when valid. ``arrival``: when it
        reached the host (s, any clock; default ``now``), what the rate limit counts by."""
        cfg = self.config
        if not self._take_token(now if arrival is None else arrival):
            self._reject("rate_limited", f"more than {cfg.max_rate:g} datagrams/s (burst {cfg.burst})")
            return None
        try:
            pose, session = parse_datagram_session(data, cfg.max_datagram, ignore_unknown=cfg.ignore_unknown)
        except KeypointError as e:
            self._reject(e.reason, str(e))
            return None
        new_session = session is not None and self._session is not None and session != self._session
        restarted = self.accepted > 0 and (new_session or pose.time < self._last_time - cfg.restart_gap)
        if pose.time < self._last_time and not restarted:
            self._reject(
                "out_of_order",
                f"time {pose.time:.3f} s is older than the last accepted "
                f"{self._last_time:.3f} s (by less than restart_gap {cfg.restart_gap:g} s)",
            )
            return None
        if restarted:
            self.stream += 1
        if session is not None:
            self._session = session
        self._last_time = pose.time
        self.accepted += 1
        self.latest.update(pose, now, stream=self.stream)
        return pose

    def poll(self, now: float | None = None) -> PoseSample:
        now = time.monotonic() if now is None else now
        for _ in range(self.config.max_per_poll):
            try:
                # NOTE: read one byte more than allowed: UDP truncates silently to the buffer
                # size, so an oversized datagram is only recognisable that way.
                data, arrival = self._receive(self.config.max_datagram + 1)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as e:  # e.g. ICMP errors surfacing on some platforms: never fatal
                self._reject("socket_error", str(e))
                break
            self.handle(data, now, arrival)
        return self.latest.sample(now)

    def _receive(self, size: int) -> tuple[bytes, float | None]:
        """One datagram and its receive time: the kernel's stamp (s, CLOCK_REALTIME), the same clock
        read now for a datagram that came without one; None when the socket is not stamped."""
        if not self._stamped:
            return self.sock.recv(size), None
        data, anc, _, _ = self.sock.recvmsg(size, socket.CMSG_SPACE(16))
        for level, kind, payload in anc:
            if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS and len(payload) >= 16:
                sec, nsec = struct.unpack("qq", payload[:16])
                return data, sec + nsec * 1e-9
        return data, time.time()

    def take_errors(self) -> list[tuple[str, str]]:
        errors, self.errors = self.errors, []
        return errors

    def counters(self) -> dict[str, int]:
        return {"accepted": self.accepted, "restarts": self.stream, **dict(self.rejected)}

    def close(self) -> None:
        self.sock.close()


def send_pose(pose: Pose, address: tuple[str, int], sock: socket.socket | None = None) -> int:
    """Send ``pose`` as one datagram in the bridge's layout (a helper for apps and tests)."""
    msg = {"names": list(pose.names), "positions": pose.positions.tolist(), "time": pose.time}
    if pose.orientations is not None:
        msg["orientations"] = pose.orientations.tolist()
    if pose.confidence is not None:
        msg["confidence"] = pose.confidence.tolist()
    data = json.dumps(msg).encode("utf-8")
    own = sock is None
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM) if own else sock
    try:
        return s.sendto(data, address)
    finally:
        if own:
            s.close()
