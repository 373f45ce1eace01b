"""UDP JSON bridge: every bad datagram is rejected with a counted reason and the bridge keeps
running; rate limiting; a stale source holds its last pose. Real sockets on 127.0.0.1."""

import json
import socket
import sys
import time

import numpy as np
import pytest

from top_core.errors import ConfigError
from top_teleop.keypoints import KeypointError
from top_teleop.skeleton import OperatorSkeleton
from top_teleop.udp_bridge import UdpBridgeConfig, UdpPoseBridge, parse_datagram, send_pose

POSE = OperatorSkeleton().neutral()


def good(**extra) -> dict:
    return {"names": list(POSE.names), "positions": POSE.positions.tolist(), **extra}


@pytest.fixture
def bridge():
    b = UdpPoseBridge(UdpBridgeConfig(port=0, max_datagram=2048, max_rate=1000.0, burst=1000, stale_timeout=0.5))
    yield b
    b.close()


@pytest.fixture
def sender():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    yield s
    s.close()


def handled(b: UdpPoseBridge) -> int:
    return b.accepted + sum(b.rejected.values())


def pump(b: UdpPoseBridge, now: float, total: int, timeout: float = 5.0):
    """Poll (at the fake time ``now``) until ``total`` datagrams were handled."""
    deadline = time.monotonic() + timeout
    sample = b.poll(now)
    while handled(b) < total and time.monotonic() < deadline:
        sample = b.poll(now)
    assert handled(b) == total, b.counters()
    return sample


def test_binds_to_loopback_by_default_and_accepts_a_pose(bridge, sender):
    assert bridge.address[0] == "127.0.0.1"
    assert UdpBridgeConfig().host == "127.0.0.1"
    send_pose(POSE.with_time(1.5), bridge.address, sender)
    s = pump(bridge, 10.0, 1)
    assert not s.stale and s.seq == 1 and s.pose.time == 1.5
    np.testing.assert_allclose(s.pose.positions, POSE.positions)


BAD = [
    (b"{not json", "malformed_json"),
    (b"[1, 2, 3]", "schema"),
    (b"\xff\xfe\x00garbage", "not_utf8"),
    (json.dumps({"names": list(POSE.names)}).encode(), "schema"),  # no positions
    (json.dumps(good(colour="red")).encode(), "schema"),  # unknown key
    (json.dumps(good(positions=[[0, 0]] * len(POSE.names))).encode(), "schema"),  # 2-vectors
    (json.dumps(good(names=[1] * len(POSE.names))).encode(), "schema"),  # not strings
    (json.dumps(good(positions=[[True, 0, 0]] * len(POSE.names))).encode(), "schema"),  # booleans
    (json.dumps(good(frame="world")).encode(), "schema"),
    (json.dumps(good(time="now")).encode(), "schema"),
    (json.dumps(good(names=list(POSE.names[:-1]) + ["nose"])).encode(), "unknown_keypoint"),
    (json.dumps(good(positions=POSE.positions[:-1].tolist())).encode(), "schema"),  # count mismatch
    (json.dumps({"names": ["pelvis"], "positions": [[0, 0, 0]]}).encode(), "missing_keypoint"),
    (json.dumps(good()).replace("0.48", "NaN", 1).encode(), "non_finite"),  # NaN literal
    (json.dumps(good()).replace("0.48", "Infinity", 1).encode(), "non_finite"),
    (json.dumps(good()).replace("0.48", "1e999", 1).encode(), "non_finite"),  # overflows to inf
    (json.dumps(good(orientations=[[0, 0, 0, 3]] * len(POSE.names))).encode(), "bad_quaternion"),
    (b"[" * 5000 + b"]" * 5000, "oversized"),
    (json.dumps(good(pad="x" * 4000)).encode(), "oversized"),
]


@pytest.mark.parametrize("data, reason", BAD)
def test_parse_names_the_reason(data, reason):
    with pytest.raises(KeypointError) as e:
        parse_datagram(data, max_datagram=2048)
    assert e.value.reason == reason, str(e.value)


def test_bad_datagrams_are_counted_and_the_bridge_keeps_running(bridge, sender):
    send_pose(POSE.with_time(1.0), bridge.address, sender)
    pump(bridge, 10.0, 1)
    for data, _ in BAD:
        sender.sendto(data, bridge.address)
    s = pump(bridge, 10.1, 1 + len(BAD))
    expected = {}
    for _, reason in BAD:
        expected[reason] = expected.get(reason, 0) + 1
    assert dict(bridge.rejected) == expected
    assert bridge.accepted == 1 and s.seq == 1 and s.pose.time == 1.0  # garbage changed nothing
    errors = bridge.take_errors()
    assert len(errors) == len(BAD) and bridge.take_errors() == []
    assert any("oversized" == r and "2048" in d for r, d in errors)
    send_pose(POSE.with_time(2.0), bridge.address, sender)  # still alive
    s = pump(bridge, 10.2, 2 + len(BAD))
    assert bridge.accepted == 2 and s.pose.time == 2.0 and not s.stale


def test_rate_limit_drops_the_excess_and_recovers():
    b = UdpPoseBridge(UdpBridgeConfig(port=0, max_rate=10.0, burst=2))
    try:
        data = [json.dumps(good(time=float(k))).encode() for k in range(21)]
        for k in range(20):  # a flood: 20 datagrams arriving within 20 ms
            b.handle(data[k], now=100.0, arrival=50.0 + 0.001 * k)
        assert b.accepted == 2 and b.rejected["rate_limited"] == 18
        assert b.handle(data[20], now=100.0, arrival=50.5) is not None  # 0.5 s later: tokens again
        assert b.accepted == 3
    finally:
        b.close()


def test_a_steady_stream_read_late_is_not_a_burst(sender):
    # 100 Hz for 0.3 s, read in one go afterwards (the node's tick came late): the kernel's
    # arrival stamps show the datagrams' own spacing, which the rate limit counts by
    b = UdpPoseBridge(UdpBridgeConfig(port=0, max_rate=120.0, burst=3))
    try:
        t0 = time.monotonic()
        for k in range(30):
            while time.monotonic() < t0 + 0.01 * k:  # the sender's own pacing (the stimulus)
                pass
            send_pose(POSE.with_time(0.01 * k), b.address, sender)
        pump(b, 0.0, 30)  # every datagram handled at one and the same reader time
        assert b._stamped == sys.platform.startswith("linux")  # Linux (CI) stamps every datagram
        if b._stamped:
            assert b.rejected["rate_limited"] == 0 and b.accepted == 30, b.counters()
        else:  # no kernel stamps on this platform: the reader's clock, as before
            assert b.accepted == 3
    finally:
        b.close()


def test_stale_source_holds_the_last_pose_and_recovers(bridge, sender):
    assert bridge.poll(0.0).pose is None and bridge.poll(0.0).stale  # nothing yet: stale, no pose
    send_pose(POSE.with_time(5.0), bridge.address, sender)
    fresh = pump(bridge, 1.0, 1)
    held = bridge.poll(1.6)  # 0.6 s > stale_timeout 0.5
    assert held.stale and held.pose is fresh.pose and held.seq == fresh.seq
    assert bridge.poll(float("nan")).stale  # a NaN clock never reads fresh
    send_pose(POSE.with_time(6.0), bridge.address, sender)
    again = pump(bridge, 1.7, 2)
    assert not again.stale and again.seq == 2


def test_out_of_order_datagrams_are_rejected(bridge, sender):
    send_pose(POSE.with_time(5.0), bridge.address, sender)
    send_pose(POSE.with_time(4.0), bridge.address, sender)
    s = pump(bridge, 1.0, 2)
    assert bridge.rejected["out_of_order"] == 1 and s.pose.time == 5.0


def test_busy_port_and_bad_config_are_config_errors(bridge):
    with pytest.raises(ConfigError, match=r"cannot bind .*choose another port \(`top teleop --port N`"):
        UdpPoseBridge(UdpBridgeConfig(port=bridge.address[1]))
    with pytest.raises(ConfigError):
        UdpBridgeConfig(max_datagram=10)
    with pytest.raises(ConfigError):
        UdpBridgeConfig(max_rate=float("nan"))


def test_deeply_nested_json_is_malformed_not_a_crash():
    with pytest.raises(KeypointError) as e:
        parse_datagram(b"[" * 30000 + b"]" * 30000, max_datagram=65507)
    assert e.value.reason in ("malformed_json", "schema")


def test_a_restarted_sender_starts_a_new_stream_small_steps_back_stay_out_of_order(bridge):
    def send(t, **extra):
        return bridge.handle(json.dumps(good(time=t, **extra)).encode(), now=100.0 + t)

    assert send(5.0) is not None and send(5.2) is not None
    assert send(5.1) is None and bridge.rejected["out_of_order"] == 1  # reordered by 0.1 s < restart_gap
    assert bridge.poll(105.2).stream == 0
    assert send(0.0) is not None  # 5.2 s back: the app restarted
    assert bridge.stream == 1 and bridge.poll(105.2).stream == 1 and bridge.counters()["restarts"] == 1
    assert send(0.05) is not None and bridge.stream == 1  # and goes on from there


def test_a_new_session_id_starts_a_new_stream_and_a_bad_one_is_a_schema_error(bridge):
    def send(t, session):
        return bridge.handle(json.dumps(good(time=t, session=session)).encode(), now=t)

    assert send(1.0, "phone-1") is not None and send(1.01, "phone-1") is not None and bridge.stream == 0
    assert send(1.02, "phone-2") is not None and bridge.stream == 1
    assert send(1.03, 7) is None and bridge.rejected["schema"] == 1
    with pytest.raises(KeypointError, match="'session' must be a string"):
        parse_datagram(json.dumps(good(session=["x"])).encode())
