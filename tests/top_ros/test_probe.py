"""top_ros.probe: a node in a context of its own, spun in the background or by its caller."""

from __future__ import annotations

import pytest
from std_msgs.msg import String

from top_ros import qos
from top_ros.probe import Probe


def test_two_probes_in_one_process_talk_and_close_cleanly():
    got: list[str] = []
    with Probe("probe_listener") as listener, Probe("probe_talker", background=False) as talker:
        with listener.lock:
            sub = listener.node.create_subscription(String, "/probe_test", lambda m: got.append(m.data), qos.CONTROL)
        pub = talker.node.create_publisher(String, "/probe_test", qos.CONTROL)
        assert talker.wait_until(lambda: pub.get_subscription_count() >= 1, timeout=20.0), "discovery"
        assert listener.wait_until(lambda: sub.get_publisher_count() >= 1, timeout=20.0), "discovery"
        pub.publish(String(data="hello"))
        assert listener.wait_until(lambda: got == ["hello"], timeout=10.0)
        assert listener.ctx.ok() and talker.ctx.ok()
    assert not listener.ctx.ok() and not talker.ctx.ok()
    listener.close()  # idempotent


def test_wait_until_times_out_false_and_background_probe_refuses_a_second_spinner():
    with Probe("probe_timeout") as p:
        assert p.wait_until(lambda: False, timeout=0.05) is False
        with pytest.raises(RuntimeError, match="spins in the background"):
            p.spin_once(0.01)
