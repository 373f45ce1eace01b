"""A scripted live UDP session, end to end in one process: a sender thread streams the recorded
`fast_wave` operator as the documented JSON datagrams at 100 Hz; the bridge, the teleop session
and the time optimizer's core run on the real clock, as the teleop and time-optimizer nodes
run them. Four things an operator meets, in order:

1. the sender starts before anyone listens, the operator standing in the neutral pose (those
   datagrams are lost; calibration uses the first ten that arrive), then starts moving;
2. a tick comes 0.3 s late (a loaded machine): 30 datagrams wait in the socket, none is
   rate-limited (the bucket refills by the kernel's arrival stamps, not the reader's lateness);
3. the sender restarts (its clock at 0 again): the clip being played ends and a new one starts;
4. the operator goes silent: no frames go out, and the time optimizer holds ("starved").
"""

from __future__ import annotations

import time

import numpy as np

from tests.udp_sender import RATE, Sender, free_port
from top_core.retiming import TimeOptimizerCore
from top_motion.kinematics import UpperBodyKinematics
from top_teleop.retarget import Retargeter
from top_teleop.session import TeleopSession
from top_teleop.udp_bridge import UdpBridgeConfig, UdpPoseBridge


def test_a_scripted_udp_operator_session():
    port = free_port()
    sender = Sender(port)
    sender.start()
    bridge = session = None
    try:
        # 1. the sender runs before the bridge exists
        deadline = time.monotonic() + 10.0
        while sender.sent < 20 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert sender.sent >= 20, "the sender thread did not start"
        bridge = UdpPoseBridge(UdpBridgeConfig(port=port, stale_timeout=0.2))
        session = TeleopSession(
            bridge, Retargeter(kinematics=UpperBodyKinematics()), period=1.0 / RATE, calibration_frames=10
        )
        core = TimeOptimizerCore("fixed", fixed_dt=0.01, control_period=0.02)
        frames, targets = [], []
        clip_ids = {0: "udp", 1: "udp/1"}
        clock = {"start": time.monotonic(), "ticks": 0}

        def run_for(seconds: float, late: float = 0.0) -> None:
            """Poll the session and run the 50 Hz control ticks that are due on the wall clock."""
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                now = time.monotonic()
                for f in session.tick(now).frames:
                    frames.append(f)
                    core.add_frame(clip_ids[f.clip], f.index, f.position, f.velocity, last=f.last, live=True)
                while clock["ticks"] < int((now - clock["start"]) / 0.02):
                    clock["ticks"] += 1
                    t = core.tick()
                    if t is not None:
                        targets.append((core.current.source_id, t))
                time.sleep(0.01)
                if late:
                    time.sleep(late)
                    late = 0.0

        run_for(0.3)
        assert session.calibrated, (session.calibration_note, bridge.counters())
        assert frames and frames[0].index == 0 and frames[0].clip == 0
        assert sender.sent > bridge.accepted  # what was sent before the port opened never arrived
        sender.go()
        run_for(1.5)  # fast_wave's reach starts after its neutral lead-in
        moved = np.ptp(np.array([f.position for f in frames]), axis=0).max()
        assert moved > 0.2, f"the robot reference moved only {moved:.3f} rad"

        # 2. one tick 0.3 s late: every queued datagram is accepted, none rate-limited
        accepted = bridge.accepted
        run_for(0.5, late=0.3)
        assert bridge.rejected["rate_limited"] == 0, bridge.counters()
        assert bridge.accepted - accepted >= 30, bridge.counters()
        indices = [f.index for f in frames]
        assert indices == list(range(len(frames))), "frame indices skipped or repeated"

        # 3. the sender restarts: clip 0 ends with a final frame, clip 1 starts at frame 0
        sender.restart()
        run_for(1.0)
        assert bridge.stream == 1 and session.clip == 1, bridge.counters()
        last0 = [f for f in frames if f.clip == 0][-1]
        assert last0.last and not last0.velocity.any()
        clip1 = [f.index for f in frames if f.clip == 1]
        assert clip1 and clip1 == list(range(len(clip1)))
        assert "udp" in core.completed and core.current.source_id == "udp/1"

        # 4. silence: the frames stop and the time optimizer holds on the last one
        sender.silence()
        run_for(0.3)  # > stale_timeout: the source goes stale
        n, held_from = len(frames), len(targets)
        run_for(0.5)
        assert len(frames) == n, "frames kept coming from a silent operator"
        held = [t for sid, t in targets[held_from:] if sid == "udp/1"]
        assert held and all(t.holding and t.hold_reason == "starved" for t in held[-5:])
        assert np.allclose(held[-1].position, held[-2].position)

        sender.speak()
        resumed_from = len(targets)
        run_for(0.5)
        assert len(frames) > n and frames[-1].clip == 1
        assert any(not t.holding for _, t in targets[resumed_from:]), "the playhead never moved again"
    finally:
        sender.close()
        if bridge is not None:
            bridge.close()
