"""The scripted teleop session's analysis, on a bag written here with known dt, lag and falls."""

import numpy as np
import pytest

from top_bringup.scripted_teleop import analyze, session_summary
from top_motion.bag import AtomicBagWriter, ensure_type


def fast_from_4_to_6(t):
    return 3.0 if 4.0 <= t <= 6.0 else 0.5


def write_reference(w, speed, duration, source_id="teleop/live"):
    """/reference/motion frames 0.01 s apart whose fastest joint moves at ``speed(t)`` rad/s."""
    store = w.store
    ensure_type(store, "top_msgs/msg/MotionFrame")
    ref = w.add_topic("/reference/motion", "top_msgs/msg/MotionFrame")
    F = store.types["top_msgs/msg/MotionFrame"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    for k in range(int(round(duration / 0.01)) + 1):
        t = k * 0.01
        ns = k * 10_000_000
        m = F(
            header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="pelvis"),
            source_id=source_id,
            frame_index=k,
            source_time=t,
            live=True,
            last_frame=False,
            joint_names=["a", "b"],
            position=np.zeros(2),
            velocity=np.array([0.1, -speed(t)]),
            base_orientation_6d=np.array([1.0, 0, 0, 0, 1, 0]),
            root_position=np.zeros(3),
        )
        w.write(ref, ns, store.serialize_cdr(m, F.__msgtype__))


def write_session(path, dts, lags, fallen_at=None, repeated=(), speed=fast_from_4_to_6, complete_at=None):
    with AtomicBagWriter(path) as w:
        store = w.store
        for t in ("top_msgs/msg/MotionTarget", "top_msgs/msg/SimStatus"):
            ensure_type(store, t)
        write_reference(w, speed, 0.02 * 0.01 / min(dts) * len(dts))
        tgt = w.add_topic("/top/target", "top_msgs/msg/MotionTarget")
        st = w.add_topic("/sim/status", "top_msgs/msg/SimStatus")
        T = store.types["top_msgs/msg/MotionTarget"]
        S = store.types["top_msgs/msg/SimStatus"]
        Header = store.types["std_msgs/msg/Header"]
        Time = store.types["builtin_interfaces/msg/Time"]
        play = 0.0
        for i, (dt, lag) in enumerate(zip(dts, lags, strict=True)):
            play += 0.02 * 0.01 / dt
            ns = (i + 1) * 20_000_000
            hdr = Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="")
            m = T(
                header=hdr,
                source_id="teleop/live",
                mode="top",
                joint_names=[],
                position=np.zeros(0),
                velocity=np.zeros(0),
                base_orientation_6d=np.zeros(6),
                z=np.zeros(0),
                encoder_id="",
                playhead=play,
                applied_dt=dt,
                dt_chunk=np.zeros(0),
                slow_factor=dt / 0.01,
                lag=lag,
                holding=False,
                hold_reason="",
                motion_complete=complete_at is not None and i >= complete_at,
            )
            w.write(tgt, ns, store.serialize_cdr(m, T.__msgtype__))
            if i in repeated:  # the same answer again, for a state the sim repeated
                w.write(tgt, ns + 1000, store.serialize_cdr(m, T.__msgtype__))
            vals = {}
            for name, f in S.__dataclass_fields__.items():  # every SimStatus field, zero-valued
                typ = str(f.type)
                vals[name] = (
                    hdr
                    if name == "header"
                    else (False if "bool" in typ else "" if "str" in typ else 0.0 if "float" in typ else 0)
                )
            vals["fallen"] = fallen_at is not None and i >= fallen_at
            vals["control_ticks"] = i + 1
            w.write(st, ns, store.serialize_cdr(S(**vals), S.__msgtype__))


def test_analysis_finds_the_slowdown_in_the_fast_part(tmp_path):
    # 10 s of operator time: dt 0.01, then 0.03 through the fast part (4-6 s), then 0.01
    dts, play = [], 0.0
    while play < 10.0:
        dt = 0.03 if 4.0 <= play <= 6.0 else 0.01
        dts.append(dt)
        play += 0.02 * 0.01 / dt
    lags = list(np.linspace(0.0, 0.8, len(dts)))
    write_session(tmp_path / "bag", dts, lags)
    r = analyze(str(tmp_path / "bag"), max_lag=1.0)
    assert r["fast_part"] == pytest.approx([4.0, 6.0])  # found from the reference's speed, not given
    assert r["dt_fast_mean"] == pytest.approx(0.03, abs=1e-3) and r["dt_slow_mean"] == pytest.approx(0.01, abs=1e-3)
    assert r["share_dt_above_0.01_fast"] > 0.95 and r["stood_throughout"] and r["lag_within_bound"]
    assert r["lag_max"] == pytest.approx(0.8)


def test_a_fall_and_a_lag_over_the_bound_are_reported(tmp_path):
    write_session(tmp_path / "bag", [0.01] * 100, [1.5] * 100, fallen_at=60)
    r = analyze(str(tmp_path / "bag"), max_lag=1.0)
    assert not r["stood_throughout"] and not r["lag_within_bound"]


def test_tables_go_to_session_md_and_between_the_readme_markers(tmp_path):
    from top_bringup import scripted_teleop as ts
    from top_bringup.report import update_readme

    write_session(tmp_path / "bag", [0.01] * 50, [0.2] * 50)
    r = {"top": {**analyze(str(tmp_path / "bag"), max_lag=1.0), "pacing": "lockstep"}}
    table = ts.write_tables(str(tmp_path / "out"), r)
    assert (tmp_path / "out" / "session.md").read_text().strip() == table.strip()
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{ts.README_BEGIN}\nold\n{ts.README_END}\nrest\n")
    update_readme(str(readme), table, ts.README_BEGIN, ts.README_END)
    text = readme.read_text()
    assert "old" not in text and "| top | 50 |" in text and text.startswith("intro") and text.endswith("rest\n")


def test_a_target_repeated_for_a_repeated_state_is_one_tick(tmp_path):
    # how often the sim repeats a state depends on the machine's load: the summary must not
    dts, lags = [0.01, 0.02, 0.03, 0.01], [0.0] * 4
    write_session(tmp_path / "once", dts, lags)
    write_session(tmp_path / "twice", dts, lags, repeated=(1, 2))
    once, twice = session_summary(str(tmp_path / "once"), 1.0), session_summary(str(tmp_path / "twice"), 1.0)
    assert twice["ticks"] == once["ticks"] == 4 and twice["dt_mean"] == once["dt_mean"] == pytest.approx(0.0175)
    assert analyze(str(tmp_path / "twice"), 1.0)["ticks"] == 4


def test_a_fall_before_the_motion_is_tabled_by_its_sim_time(tmp_path):
    from top_bringup import scripted_teleop as ts

    write_session(tmp_path / "bag", [0.01] * 50, [0.2] * 50, fallen_at=30)
    r = analyze(str(tmp_path / "bag"), max_lag=1.0)
    r = {**r, "fell_at_operator_time": None}  # no target of the motion had played before the fall
    table = ts.write_tables(str(tmp_path / "out"), {"top": r})
    assert f"no (at sim time {r['fell_at_sim_time']:.2f} s, before the motion)" in table


def test_the_fastest_window_is_found_in_any_clip_and_a_short_clip_is_one_window():
    from types import SimpleNamespace

    from top_bringup.scripted_teleop import fastest_window

    def frames(sid, speed, duration):
        return [
            SimpleNamespace(source_id=sid, source_time=k * 0.01, velocity=[speed(k * 0.01)])
            for k in range(int(round(duration / 0.01)) + 1)
        ]

    slow = frames("op", lambda t: 0.5, 10.0)
    fast_later = frames("op/1", lambda t: 2.0 if 7.5 <= t <= 9.5 else 0.2, 12.0)
    assert fastest_window(slow + fast_later) == pytest.approx(("op/1", 7.5, 9.5))  # a restart's clip
    assert fastest_window(frames("short", lambda t: 1.0, 1.0)) == ("short", 0.0, 2.0)
    assert fastest_window([]) is None


def test_the_session_summary_reports_the_fastest_two_seconds_and_the_calibration(tmp_path):
    dts, play = [], 0.0
    while play < 10.0:
        dts.append(0.04 if 4.0 <= play <= 6.0 else 0.01)
        play += 0.02 * 0.01 / dts[-1]
    write_session(tmp_path / "bag", dts, [0.1] * len(dts))
    r = session_summary(str(tmp_path / "bag"), 1.0)
    assert r["fastest_2s_operator_window"] == {
        "clip": "teleop/live",
        "from": pytest.approx(4.0),
        "to": pytest.approx(6.0),
    }
    assert r["dt_fastest_2s_mean"] == pytest.approx(0.04, abs=2e-3) and r["dt_fastest_2s_max"] == 0.04
    assert r["dt_mean"] < r["dt_fastest_2s_mean"] and r["reference_reached_robot"]
    assert r["calibration"] == {"calibrated": None, "note": "/teleop/status was not recorded"}


def test_a_session_that_never_reached_the_robot_still_has_its_record(tmp_path):
    from top_bringup.scripted_teleop import failed_session_summary

    write_session(tmp_path / "bag", [0.01] * 5, [0.0] * 5)
    r = failed_session_summary(str(tmp_path / "bag"), "no /top/target followed the operator")
    assert r["reference_reached_robot"] is False and r["error"].startswith("no /top/target")
    assert r["stood_throughout"] is True and r["control_ticks"] == 5


def test_the_analysis_ends_where_the_motion_is_executed_not_where_the_graph_stopped(tmp_path):
    # the graph is stopped some ticks after the motion is executed, how many depends on the load
    write_session(tmp_path / "short", [0.01] * 60, [0.1] * 60, complete_at=40)
    write_session(tmp_path / "long", [0.01] * 90, [0.1] * 90, complete_at=40)
    short, long = analyze(str(tmp_path / "short"), 1.0), analyze(str(tmp_path / "long"), 1.0)
    assert short["ticks"] == long["ticks"] == 41


def test_a_bag_reads_with_the_definitions_it_was_written_with():
    """The committed session bags were recorded before MotionTarget gained encoder_id: read with
    today's .msg file their CDR would not parse; read with the bag's own definition it does."""
    import pathlib

    from top_bringup.scripted_teleop import read_topic

    bag = pathlib.Path(__file__).resolve().parents[2] / "docs" / "results" / "teleop" / "bag_top"
    targets = read_topic(str(bag), "/top/target")
    assert len(targets) > 100 and not hasattr(targets[0], "encoder_id")
    live = [t for t in targets if t.source_id]
    # the fields line up: each slow factor is its applied dt over the frame period
    assert all(0.0 < t.applied_dt <= 0.1 and t.slow_factor == pytest.approx(t.applied_dt / 0.01) for t in live)
    heads = [t.playhead for t in live if t.source_id == live[0].source_id]
    assert heads == sorted(heads) and heads[-1] > heads[0]


def test_the_end_state_is_the_status_of_the_tick_the_motion_was_executed_on_or_none():
    """The summary's end state: the first fallen status; else exactly the status of the tick that
    reported the motion executed (never a later one, whose hash depends on when the graph
    stopped, nor the last one recorded before it); a missing one is named, not replaced."""
    from types import SimpleNamespace as S

    from top_bringup.scripted_teleop import end_status

    status = [S(sim_time=0.02 * i, fallen=False, state_hash=f"h{i}") for i in range(10)]
    end, note = end_status(status, False, round(0.1 * 1e9))
    assert (end.state_hash, note) == ("h5", "")
    missing = [s for s in status if s.state_hash != "h5"]
    end, note = end_status(missing, False, round(0.1 * 1e9))
    assert end is None and "t = 0.100 s" in note and "not recorded" in note
    fallen = status[:3] + [S(sim_time=0.06, fallen=True, state_hash="f")] + status[4:]
    assert end_status(fallen, True, None) == (fallen[3], "")
    end, note = end_status(status, False, None)
    assert end is status[-1] and "never reported executed" in note
