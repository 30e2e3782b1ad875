"""The full loop on the twin: touches, refusals before anything moves, and safe recovery from failures."""

import io
import json

import numpy as np
import pytest

from arpa.acquire import drift_spread_px, look
from arpa.controller import (
    Controller,
    ControllerConfig,
    Event,
    State,
    acquisition,
    next_state,
    one_marker_centres,
    sighting,
    spread_px,
)
from arpa.demo import EXIT_OK, EXIT_REFUSED, run_demo
from arpa.exercises.twin_scenes import FailingCamera
from arpa.kinematics import joint_frames, tip_position
from arpa.mirror import Mirror
from arpa.ready import ReadySignal, wait_for_key
from arpa.vision import Marker


@pytest.fixture
def twin_controller(home_rig):
    twin, camera, calibration = home_rig
    return twin, Controller(twin, camera, calibration, ControllerConfig())


def cycle(controller):
    controller.ready()
    return controller.run_cycle(timeout=1)


def assert_nothing_moved(twin):
    q = twin.trajectory.q
    assert len(q) == 0 or np.allclose(q, twin.model.home, atol=1e-9)


def test_the_exact_twin_demo_touches_20_seeded_random_placements(tmp_path):
    out = run_demo(
        seed=11,
        n_random=20,
        json_path=str(tmp_path / "run.json"),
        out_dir=tmp_path,
        log=lambda *a: None,
        servo_errors=None,
        arm_calibration=False,
    )
    records = [json.loads(line) for line in (tmp_path / "run.json").read_text().splitlines()]
    assert out.exit_code == EXIT_OK and len(records) == 20
    errors = [r["error_mm"] for r in records]
    assert all(r["ok"] and r["moved"] for r in records), [r["reason"] for r in records if not r["ok"]]
    assert max(errors) <= 3.0, errors
    assert {
        "target_xy",
        "detected_xy",
        "q_touch",
        "tip_xyz",
        "error_mm",
        "touch_s",
        "cycle_s",
        "ok",
        "reason",
        "moved",
    } <= set(records[0])
    assert out.html_path.exists() and out.html_path.stat().st_size > 10_000
    assert out.png_path.exists()


def test_unreachable_and_off_table_targets_are_refused_before_anything_moves(tmp_path):
    out = run_demo(
        targets=[(0.30, 0.10), (0.9, 0.0)], out_dir=tmp_path, log=lambda *a: None, arm_calibration=False
    )
    assert out.exit_code == EXIT_REFUSED
    far, off = out.records
    assert not far["ok"] and not far["moved"] and "out of reach" in far["reason"]
    assert not off["ok"] and not off["moved"] and "off the simulated table" in off["reason"]


def test_no_marker_is_refused_and_nothing_moves(twin_controller):
    twin, controller = twin_controller
    result = cycle(controller)
    assert not result.ok and not result.moved and not result.error
    assert "no marker" in result.reason
    assert_nothing_moved(twin)


def test_two_similar_markers_are_refused(twin_controller):
    twin, controller = twin_controller
    twin.add_marker((0.12, 0.05))
    twin.add_marker((0.15, -0.06))
    result = cycle(controller)
    assert not result.ok and not result.moved and "several markers" in result.reason
    assert_nothing_moved(twin)


def test_without_a_ready_signal_nothing_happens(twin_controller):
    twin, controller = twin_controller
    twin.add_marker((0.12, 0.05))
    result = controller.run_cycle(timeout=0.01)
    assert not result.ok and result.reason == "no ready signal"
    assert_nothing_moved(twin)


def test_the_cycle_keeps_every_joint_above_the_table_and_ends_at_home(twin_controller):
    twin, controller = twin_controller
    twin.add_marker((0.10, -0.08))
    result = cycle(controller)
    assert result.ok, result.reason
    z = joint_frames(twin.model, twin.trajectory.q)[:, :, 2, 3]
    assert z[:, 2:5].min() >= controller.config.joint_clearance - 1e-3
    assert z[:, 5].min() >= controller.config.touch_height - 5e-4  # the tip goes no lower than the touch
    np.testing.assert_allclose(twin.positions(), twin.model.home, atol=1e-3)
    states = [e[0] for e in result.events if e[3].startswith("-> ")]
    assert states == ["acquire", "plan", "approach", "touch", "dwell", "return", "idle"]
    assert result.touch_s < result.cycle_s


def test_a_marker_moved_during_the_approach_aborts_and_goes_home(twin_controller):
    twin, controller = twin_controller
    marker = twin.add_marker((0.12, -0.05))

    def nudge(state):
        if state is State.APPROACH:
            twin.move_marker(marker, (0.16, 0.03))

    controller.on_transition = nudge
    result = cycle(controller)
    assert result.moved and not result.ok and "moved" in result.reason
    np.testing.assert_allclose(twin.positions(), twin.model.home, atol=1e-3)


def test_a_failure_mid_cycle_brings_the_arm_home(twin_controller, rig):
    twin, controller = twin_controller
    controller.camera = FailingCamera(rig[1], controller.config.early_frames)  # dies at the look from above
    twin.add_marker((0.12, 0.04))
    result = cycle(controller)
    assert result.error and result.moved and "camera unplugged" in result.reason
    np.testing.assert_allclose(twin.positions(), twin.model.home, atol=1e-3)


def event_times(result, state):
    """(arm clock, wall clock) of entering `state` in a cycle's events."""
    (event,) = [e for e in result.events if e[3] == f"-> {state}"]
    return event[1], event[2]


def test_the_dwell_passes_on_the_arms_clock_behind_any_interface(twin_controller, rig):
    twin, controller = twin_controller
    controller.arm = Mirror([twin])  # not a Twin itself: the controller must not care
    controller.config = ControllerConfig(dwell_s=3.0)
    twin.add_marker((0.12, 0.04))
    result = cycle(controller)
    assert result.ok, result.reason
    arm_dwell, wall_dwell = event_times(result, "dwell")
    arm_return, wall_return = event_times(result, "return")
    assert arm_return - arm_dwell == pytest.approx(3.0, abs=0.03)  # three simulated seconds at the marker
    assert wall_return - wall_dwell < 1.5  # simulated, not slept on the wall clock


class SleeplessMirror(Mirror):
    """A mirror whose clock fails when asked to wait while failing() is true (a lost connection during the
    dwell)."""

    def __init__(self, arms, failing):
        super().__init__(arms)
        self.failing = failing

    def sleep(self, seconds):
        if self.failing():
            raise OSError("connection lost")
        super().sleep(seconds)


def test_a_failure_at_the_marker_lifts_straight_up_before_going_home(twin_controller):
    twin, controller = twin_controller
    controller.arm = SleeplessMirror([twin], lambda: controller.state is State.DWELL)
    twin.add_marker((0.12, 0.04))
    result = cycle(controller)
    assert result.error and "connection lost" in result.reason and result.moved
    tips = tip_position(twin.model, twin.trajectory.q)
    touched = np.flatnonzero(np.all(np.isclose(tips, result.tip_xyz, atol=1e-9), axis=1))[-1]
    lifted = np.asarray(result.tip_xyz) + [0, 0, controller.config.approach_height]
    near_lifted = np.flatnonzero(np.linalg.norm(tips[touched:] - lifted, axis=1) < 1e-3)
    assert near_lifted.size, "the arm never stopped straight above the touch point"
    after = tips[touched : touched + near_lifted[0] + 1]  # from the touch to the lifted pose
    assert np.abs(after[:, :2] - np.asarray(result.tip_xyz[:2])).max() < 0.01
    np.testing.assert_allclose(twin.positions(), twin.model.home, atol=1e-3)


def test_ready_from_a_terminal_key(monkeypatch):
    signal = ReadySignal()
    monkeypatch.setattr("sys.stdin", io.StringIO("\n"))
    assert wait_for_key(signal, prompt="") and signal.wait(0)
    monkeypatch.setattr("sys.stdin", io.StringIO(""))
    assert not wait_for_key(signal, prompt="") and not signal.is_set()


@pytest.mark.firmware
def test_the_serial_arm_path_completes_a_cycle_against_the_simulated_firmware(tmp_path):
    from arpa.firmware import missing_tools, simulated

    if missing_tools():
        pytest.skip(f"firmware tools missing: {missing_tools()}")
    with simulated() as firmware:
        out = run_demo(targets=[(0.12, 0.03)], port=firmware.port, out_dir=tmp_path, log=lambda *a: None)
        pulses = firmware.pulse_widths(3)  # the shoulder servo's pin: it really moved
    (record,) = out.records
    assert out.exit_code == EXIT_OK and record["ok"] and record["error_mm"] <= 3.0, record
    widths = [w for _, w in pulses]
    assert max(widths) - min(widths) > 100


# The state machine's two decisions, and the seams that let a lesson plug in the student's versions.


def blob(area, center=(320.0, 240.0)):
    """A detected red blob of `area` pixels (only area and centre matter to the controller's decisions)."""
    return Marker(
        center=center, area=float(area), circularity=0.9, mean_hsv=(0.0, 220.0, 200.0), bbox=(0, 0, 1, 1)
    )


def test_the_transitions_take_a_good_cycle_from_idle_round_to_idle():
    state, visited = State.IDLE, []
    for event in (
        Event.READY,
        Event.FOUND,
        Event.PLANNED,
        Event.ARRIVED,
        Event.ARRIVED,
        Event.WAITED,
        Event.ARRIVED,
    ):
        state = next_state(state, event)
        visited.append(state.value)
    assert visited == ["acquire", "plan", "approach", "touch", "dwell", "return", "idle"]


def test_refusals_end_where_the_arm_is_until_it_has_moved_and_failures_go_home_once():
    assert next_state(State.ACQUIRE, Event.REFUSED) is State.IDLE
    assert next_state(State.PLAN, Event.REFUSED) is State.IDLE
    assert next_state(State.APPROACH, Event.REFUSED) is State.RETURN
    for state in (State.ACQUIRE, State.PLAN, State.APPROACH, State.TOUCH, State.DWELL):
        assert next_state(state, Event.FAILED) is State.RETURN
    assert next_state(State.RETURN, Event.FAILED) is State.IDLE
    with pytest.raises(ValueError, match="no transition from state"):
        next_state(State.IDLE, Event.ARRIVED)
    with pytest.raises(ValueError, match="no transition"):
        next_state("idle", "ready")


def test_a_frame_is_ambiguous_only_when_a_second_blob_is_nearly_as_large():
    assert sighting([], 0.5) == "none"
    assert sighting([blob(200)], 0.5) == "one"
    assert sighting([blob(200), blob(99)], 0.5) == "one"  # a speck next to the marker
    assert sighting([blob(200), blob(100)], 0.5) == "several"  # at the ratio: ambiguous
    assert sighting([blob(200), blob(20), blob(10)], 0.5) == "one"


def test_acquisition_verdicts_follow_the_shares_of_frames():
    config = ControllerConfig()  # 80 % of 5 frames, 2 px spread
    one, two = [blob(200)], [blob(200), blob(180)]
    assert acquisition([one] * 5, config) == "found"
    assert acquisition([one] * 4 + [[]], config) == "found"  # exactly the share
    assert acquisition([one] * 3 + [[], []], config) == "none"
    assert acquisition([two] * 2 + [one] * 3, config) == "several"  # 3 of 5 left: cannot reach 80 %
    assert acquisition([two] + [one] * 3 + [[]], config) == "none"
    wobbly = [[blob(200, (320.0 + 3 * (-1) ** i, 240.0))] for i in range(5)]
    assert spread_px([m[0].center for m in wobbly]) == pytest.approx(2.939, abs=1e-3)
    assert acquisition(wobbly, config) == "unsteady"
    with pytest.raises(ValueError, match="at least one frame"):
        acquisition([], config)


def judged(markers_per_frame, config=None, judge=acquisition):
    """look() over scripted frames (frame k shows markers_per_frame[k]): the Look, and the judge's calls."""
    calls, frames = [], iter(range(len(markers_per_frame)))

    def recorded(markers, rules):
        calls.append((markers, rules))
        return judge(markers, rules)

    config = config or ControllerConfig()  # 3 frames early, else 5
    return look(lambda: next(frames), lambda k: markers_per_frame[k], recorded, config), calls


def drifting(px_per_frame, n=5):
    return [[blob(200, (320.0 + px_per_frame * k, 240.0))] for k in range(n)]


def test_three_clean_frames_are_enough_and_any_doubt_reads_all_five():
    one = [blob(200)]
    seen, calls = judged([one] * 5)
    assert (seen.verdict, len(seen.frames), len(calls)) == ("found", 3, 1)
    seen, calls = judged([one, [], one, one, one])  # a frame without it: the five vote, 4 of 5
    assert (seen.verdict, len(seen.frames)) == ("found", 5)
    assert [len(m) for m, _ in calls] == [3, 5]  # each call kept the frames it was asked about
    assert judged([one, [], one, [], one])[0].verdict == "none"
    several = [blob(200), blob(180)]
    assert len(judged([one, several, one, one, one])[0].frames) == 5  # ambiguous early: all five
    # jitter of +-1.5 px: 1.41 px of spread over 3 frames, over their 1.15 px (drift_spread_px), so all
    # five are judged: 1.47 px, under 2 px
    jitter = [[blob(200, (320.0 + 1.5 * (-1) ** k, 240.0))] for k in range(5)]
    seen, _ = judged(jitter)
    assert (seen.verdict, len(seen.frames)) == ("found", 5)


def test_a_drift_is_judged_alike_on_three_frames_and_on_five():
    # 2 px of spread over 5 frames is a drift of 2 / sqrt(2) = 1.414 px a frame
    for v, verdict in ((1.40, "found"), (1.43, "unsteady")):
        early, _ = judged(drifting(v))
        every, _ = judged(drifting(v), ControllerConfig(early_frames=5))
        assert (early.verdict, every.verdict) == (verdict, verdict)
        assert (len(early.frames), len(every.frames)) == ((3 if verdict == "found" else 5), 5)


def test_the_early_round_needs_every_frame_and_at_least_two():
    # a looser vote (2 of 3 would pass at 0.6) does not loosen the early round: a missing frame reads all 5,
    # and a 2.2 px/frame drift is unsteady there
    loose = ControllerConfig(min_found_fraction=0.6)
    gappy = drifting(2.2)
    gappy[1] = []
    seen, _ = judged(gappy, loose)
    assert (seen.verdict, len(seen.frames)) == ("unsteady", 5)
    # one early frame shows no spread at all: no early round then, all five are judged
    seen, calls = judged(drifting(50.0), ControllerConfig(early_frames=1))
    assert (seen.verdict, len(seen.frames), len(calls)) == ("unsteady", 5, 1)
    # more early frames than frames: one round of all the frames
    seen, calls = judged([[blob(200)]] * 2, ControllerConfig(frames=2))
    assert (seen.verdict, len(seen.frames), len(calls)) == ("found", 2, 1)


def test_a_verdict_that_is_no_verdict_is_refused_in_either_round():
    with pytest.raises(ValueError, match="not 'yes'"):
        judged([[blob(200)]] * 5, judge=lambda markers, config: "yes" if len(markers) == 3 else "found")


def test_the_early_spread_lets_no_faster_drift_through_than_all_frames():
    for k, n in ((3, 5), (2, 10), (5, 5)):
        steps = np.arange(n, dtype=float)[:, None] * [1.0, 0.5]  # a constant drift, px per frame
        assert spread_px(steps[:k]) == pytest.approx(drift_spread_px(spread_px(steps), k, n))


def test_seven_of_ten_frames_meet_a_seventy_percent_share():
    """0.7 * 10 is 7.000000000000001 in floating point: the share is compared as a fraction."""
    config = ControllerConfig(frames=10, min_found_fraction=0.7)
    assert acquisition([[blob(200)]] * 7 + [[]] * 3, config) == "found"
    centres = one_marker_centres([[blob(200, (1.0, 2.0))], [], [blob(9), blob(9)]], 0.5)
    assert np.allclose(centres, [[1.0, 2.0]])


def test_a_plugged_in_acquisition_decides_and_its_verdict_is_explained(twin_controller, rig):
    twin, _ = twin_controller
    twin.add_marker((0.12, 0.05))
    controller = Controller(twin, rig[1], rig[2], acquisition=lambda markers, config: "several")
    result = cycle(controller)
    assert not result.ok and not result.moved and "several markers" in result.reason
    controller.acquisition = lambda markers, config: "yes"
    result = cycle(controller)
    assert result.error and not result.moved and "'yes'" in result.reason
    assert_nothing_moved(twin)


def test_a_plugged_in_transition_function_runs_the_cycle(twin_controller, rig):
    twin, _ = twin_controller
    twin.add_marker((0.12, 0.05))
    seen = []

    def transition(state, event):
        seen.append((state, event))
        return next_state(state, event)

    result = cycle(Controller(twin, rig[1], rig[2], transition=transition))
    assert result.ok and len(seen) == 7
    assert seen[0] == (State.IDLE, Event.READY) and seen[-1] == (State.RETURN, Event.ARRIVED)


@pytest.mark.parametrize(
    "transition, why",
    [
        (lambda state, event: "acquire", "not a State"),
        (lambda state, e: State.ACQUIRE if state is State.RETURN else next_state(state, e), "did not end"),
        (lambda state, e: 1 / 0 if state is State.TOUCH else next_state(state, e), "ZeroDivisionError"),
    ],
)
def test_a_broken_transition_function_ends_the_cycle_at_home(twin_controller, rig, transition, why):
    twin, _ = twin_controller
    twin.add_marker((0.12, 0.05))
    result = cycle(Controller(twin, rig[1], rig[2], transition=transition))
    assert result.error and not result.ok and why in result.reason
    np.testing.assert_allclose(twin.positions(), twin.model.home, atol=1e-3)


def test_a_skipped_state_uses_nothing_from_an_earlier_cycle(twin_controller, rig):
    twin, controller = twin_controller
    twin.add_marker((0.12, 0.05))
    assert cycle(controller).ok
    controller.transition = lambda state, e: State.PLAN if state is State.IDLE else next_state(state, e)
    result = cycle(controller)
    assert result.error and not result.moved and "error in state plan" in result.reason
