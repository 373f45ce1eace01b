"""The viz node in process: a busy port is a start-up refusal that names the port."""

import socket

import pytest
from rclpy.parameter import Parameter

from top_core.errors import ConfigError


def test_a_busy_port_is_refused_naming_it(ctx):
    from top_bringup.viz_node import Viz

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(ConfigError, match=f"cannot serve Foxglove on 127.0.0.1:{port}.*parameter port"):
            Viz(context=ctx, parameter_overrides=[Parameter("port", value=port), Parameter("scene", value=False)])


def test_the_server_listens_on_loopback_on_the_port_it_names(ctx):
    from top_bringup.viz_node import HOST, Viz

    node = Viz(context=ctx, parameter_overrides=[Parameter("port", value=0), Parameter("scene", value=False)])
    try:
        assert HOST == "127.0.0.1" and node.port > 0 and node.ready
        assert node.state == f"serving Foxglove on ws://127.0.0.1:{node.port}"
        with socket.create_connection((HOST, node.port), timeout=5):
            pass
    finally:
        node.destroy_node()
