"""A node process started by the launcher ends with it.

The launcher stops its nodes on SIGINT or SIGTERM; a launcher that is killed outright (SIGKILL,
or an out-of-memory kill) cannot, and its nodes, each in a session of its own, would run on:
a realtime sim left behind takes a share of the CPU from every later graph. The launcher names
itself in ``TOP_LAUNCHER_PID``; a node started with it watches its parent and, once the parent
is another process (the launcher is gone), sends itself SIGTERM, which rclpy turns into a clean
shutdown. A node started by hand (no variable) is not watched, and the variable is removed from
the node's environment, so a process the node starts is not watched either.
"""

from __future__ import annotations

import os
import signal
import threading

LAUNCHER_PID = "TOP_LAUNCHER_PID"
POLL_S = 1.0


def launcher_gone(expected: int) -> bool:
    return os.getppid() != expected


def exit_with_launcher(env=None, poll_s: float = POLL_S) -> threading.Thread | None:
    """Start the watch (a daemon thread) when ``env`` (default: os.environ) names a launcher."""
    env = os.environ if env is None else env
    value = env.pop(LAUNCHER_PID, "")  # not inherited by processes this one starts
    if not value:
        return None
    try:
        expected = int(value)
    except ValueError:
        from top_core.errors import ConfigError

        raise ConfigError(f"{LAUNCHER_PID}={value!r}: expected the launcher's process id") from None
    stop = threading.Event()

    def watch() -> None:
        while not stop.wait(poll_s):
            if launcher_gone(expected):
                os.kill(os.getpid(), signal.SIGTERM)
                return

    t = threading.Thread(target=watch, name="exit_with_launcher", daemon=True)
    t.stop = stop  # type: ignore[attr-defined]
    t.start()
    return t
