"""Nothing lost, nothing left over the table: signals, faults in the safe return, leftovers after a kill."""

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from arpa.arm_interface import command_pulses
from arpa.controller import Controller, ControllerConfig, State
from arpa.interrupts import Interrupted, raise_on_signals
from arpa.kinematics import tip_position
from arpa.mirror import Mirror
from arpa.model import load_arm
from arpa.touch_plan import lift_off


@pytest.fixture
def twin(home_rig):
    return home_rig[0]


def at_home(twin):
    return np.allclose(twin.positions(), twin.model.home, atol=1e-3)


# --- signals at a known phase, in this process (a real signal to ourselves) -------------------------------
def signal_on(states, signum):
    """on_transition hook: send `signum` to this process on entering each of `states` (once each)."""
    pending = list(states)

    def hook(state):
        if pending and state is pending[0]:
            pending.pop(0)
            os.kill(os.getpid(), signum)

    return hook


@pytest.mark.parametrize(
    "signum, state",
    [(signal.SIGINT, State.DWELL), (signal.SIGTERM, State.TOUCH), (signal.SIGTERM, State.RETURN)],
)
def test_a_signal_mid_cycle_brings_the_arm_home_and_is_raised_again(twin, rig, signum, state):
    hook = signal_on([state], signum)
    controller = Controller(twin, rig[1], rig[2], ControllerConfig(), on_transition=hook)
    twin.add_marker((0.12, 0.04))
    controller.ready()
    with raise_on_signals(), pytest.raises(Interrupted) as exc:
        controller.run_cycle(timeout=1)
    result = controller.last_result
    assert exc.value.exit_code == 128 + signum
    assert result.interrupted == signal.Signals(signum).name and not result.ok and result.moved
    assert result.reason == f"interrupted by {signal.Signals(signum).name} in state {state.value}"
    assert result.left_at == "home" and at_home(twin)


def test_a_second_signal_during_the_return_stops_the_arm_where_it_is(twin, rig):
    hook = signal_on([State.DWELL, State.RETURN], signal.SIGINT)
    controller = Controller(twin, rig[1], rig[2], ControllerConfig(), on_transition=hook)
    twin.add_marker((0.12, 0.04))
    controller.ready()
    with raise_on_signals(), pytest.raises(Interrupted):
        controller.run_cycle(timeout=1)
    result = controller.last_result
    assert result.left_at.startswith("stopped where it is by a second signal, holding with the tip at")
    q = twin.positions()
    twin.sleep(1.0)
    np.testing.assert_allclose(twin.positions(), q, atol=1e-9)  # held, not still on its way home
    assert not at_home(twin)


# --- faults injected at each step of the safe return ------------------------------------------------------
class FaultyArm(Mirror):
    """The twin behind a mirror whose clock fails at the dwell (when at_dwell() says so), and whose `fault`
    step of the safe return (stop, lift, fold or home) then raises too."""

    def __init__(self, twin, fault, at_dwell=lambda: True):
        super().__init__([twin])
        self.twin, self.fault, self.failed, self.steps, self.at_dwell = twin, fault, False, [], at_dwell

    def sleep(self, seconds):
        if not self.at_dwell():
            return super().sleep(seconds)
        self.failed = True
        raise OSError("connection lost")

    def stop(self):
        self.steps.append("stop")
        if self.failed and self.fault == "stop":
            raise OSError("lost STOP reply")
        super().stop()

    def move_to(self, q, duration=None):
        if self.failed:
            lifted = lift_off(self.model, self.positions(), ControllerConfig().approach_height)
            step = (
                "home"
                if np.allclose(q, self.model.home)
                else "lift"
                if lifted and np.allclose(q, lifted[0])
                else "fold"
            )
            self.steps.append(step)
            if step == self.fault:
                raise OSError(f"lost the {step} move")
        return super().move_to(q, duration)


@pytest.mark.parametrize("fault", ["stop", "lift", "fold", "home"])
def test_every_step_of_the_safe_return_is_tried_when_one_fails(twin, rig, fault, caplog):
    arm = FaultyArm(twin, fault, at_dwell=lambda: controller.state is State.DWELL)
    controller = Controller(arm, rig[1], rig[2], ControllerConfig(home_rule="2018"))
    twin.add_marker((0.16, 0.0))  # far out: the shoulder leans forward, so 2018's way home folds first
    controller.ready()
    result = controller.run_cycle(timeout=1)
    assert result.error and "connection lost" in result.reason
    assert {"stop", "lift", "fold", "home"} <= set(arm.steps), arm.steps
    assert f"safe return: {fault} failed" in caplog.text
    if fault == "home":  # lifted and folded, but not home: it says where
        tip_z = tip_position(twin.model, twin.positions())[2]
        assert (
            result.left_at.startswith("holding with the tip at") and tip_z > controller.config.approach_height
        )
    else:
        assert result.left_at == "home" and at_home(twin)


# --- the command line: exit codes, the one line, the records (the twin) -----------------------------------
def demo(args, tmp_path):
    """Start `python -m arpa demo -v ...` writing records to tmp_path/run.jsonl; lines on a queue."""
    env = dict(os.environ, ARPA_DATA_DIR=str(tmp_path / "data"))
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "arpa",
            "demo",
            "-v",
            "--no-arm-calibration",
            "--out",
            str(tmp_path),
            "--json",
            str(tmp_path / "run.jsonl"),
            *args,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    lines, err = queue.Queue(), []
    proc.pumps = [
        threading.Thread(target=_pump, args=(stream, lines, keep), daemon=True)
        for stream, keep in ((proc.stdout, None), (proc.stderr, err))
    ]
    for pump in proc.pumps:
        pump.start()
    return proc, lines, err


def finish(proc, timeout=120):
    """The demo's exit code once it ended and its output was read to the end."""
    code = proc.wait(timeout=timeout)
    for pump, stream in zip(proc.pumps, (proc.stdout, proc.stderr)):
        pump.join(timeout=10)
        stream.close()
    return code


def _pump(stream, lines, keep):
    for line in stream:
        lines.put(line)
        if keep is not None:
            keep.append(line)


def wait_for(lines, text, timeout=120.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if text in lines.get(timeout=0.5):
                return
        except queue.Empty:
            pass
    raise AssertionError(f"the demo never printed {text!r}")


def records(tmp_path):
    return [json.loads(line) for line in (tmp_path / "run.jsonl").read_text().splitlines()]


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_the_demo_exits_130_or_143_with_one_line_and_keeps_its_records(tmp_path, signum):
    proc, lines, err = demo(["--count", "20", "--seed", "3"], tmp_path)
    wait_for(lines, "cycle 1: touched")
    proc.send_signal(signum)
    assert finish(proc) == 128 + signum
    text = "".join(err)
    assert "Traceback" not in text
    last = [line for line in text.splitlines() if line.startswith("arpa demo:")]
    name = signal.Signals(signum).name
    assert len(last) == 1 and last[0].startswith(f"arpa demo: stopped by {name} ")
    kept = records(tmp_path)
    assert 1 <= len(kept) < 20 and last[0].endswith(f"{len(kept)} record(s) kept")
    assert all(r["ok"] or r["interrupted"] == name for r in kept)
    assert all(r["left_at"] in ("home", "where it was (nothing moved)") for r in kept)


# --- the serial path: the simulated firmware, realtime -----------------------------------------------------
@pytest.fixture
def firmware():
    from arpa.firmware import missing_tools, simulated

    if missing_tools():
        pytest.skip(f"firmware tools missing: {missing_tools()}")
    with simulated(realtime=True) as sim:
        yield sim


def held_pulses(firmware, seconds=1.0):
    """The servo pulses now, after checking they do not change for `seconds` (simulated)."""
    firmware.wait(0.1)
    before = firmware.frames()[1][-1]
    firmware.wait(seconds)
    after = firmware.frames()[1][-1]
    np.testing.assert_allclose(before, after, atol=1.5)  # the pulse log is exact to about 1 us
    return after


def wait_for_pulses(firmware, condition, timeout=10.0):
    """Poll the pulse log (wall clock, every 10 ms) until `condition(latest pulses)` holds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition(firmware.frames()[1][-1]):
            return True
        time.sleep(0.01)
    return False


@pytest.mark.firmware
def test_ctrl_c_at_the_marker_brings_the_real_arm_path_home(tmp_path, firmware):
    proc, lines, err = demo(["--port", firmware.port, "--target", "0.12", "-3e-2", "--dwell", "30"], tmp_path)
    wait_for(lines, "-> dwell")
    proc.send_signal(signal.SIGINT)
    assert finish(proc) == 130, "".join(err)[-2000:]
    (record,) = records(tmp_path)
    assert record["interrupted"] == "SIGINT" and "in state dwell" in record["reason"]
    assert record["left_at"] == "home"
    home = command_pulses(load_arm("arpa2018"), load_arm("arpa2018").home)
    np.testing.assert_allclose(held_pulses(firmware), home, atol=1.5)


@pytest.mark.firmware
def test_a_second_ctrl_c_during_the_return_stops_the_real_arm_path_where_it_is(tmp_path, firmware):
    proc, lines, err = demo(["--port", firmware.port, "--target", "0.16", "0.0", "--dwell", "30"], tmp_path)
    wait_for(lines, "-> dwell")
    proc.send_signal(signal.SIGINT)
    wait_for(lines, "-> return")
    leaving_from = firmware.frames()[1][-1]
    began = wait_for_pulses(firmware, lambda now: np.abs(now - leaving_from).max() > 5)
    assert began, "the return never began"
    proc.send_signal(signal.SIGINT)  # on the way up
    assert finish(proc) == 130, "".join(err)[-2000:]
    (record,) = records(tmp_path)
    assert record["left_at"].startswith("stopped where it is by a second signal")
    home = command_pulses(load_arm("arpa2018"), load_arm("arpa2018").home)
    assert np.abs(held_pulses(firmware) - home).max() > 20  # held short of home: it did not go on


# --- nothing outlives its parent ----------------------------------------------------------------------------
def alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:
        return f.read().split(") ")[1][0] != "Z"


def processes_using(folder):
    """Pids of live processes whose command line names `folder` (the simulator gets its log path)."""
    pids = []
    for entry in os.listdir("/proc"):
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                if folder.encode() in f.read() and alive(int(entry)):
                    pids.append(int(entry))
        except (OSError, ValueError):
            continue
    return pids


def wait_gone(check, timeout=10.0):
    deadline = time.monotonic() + timeout
    while check() and time.monotonic() < deadline:
        time.sleep(0.1)
    return not check()


KILLED_PARENT = """
import os, sys, time
{setup}
print("IDS", *ids, flush=True)
time.sleep(600)
"""


def killed_parent(setup, tmp_path):
    """Run a Python child doing `setup` (which sets ids), read the ids it prints, SIGKILL it."""
    env = dict(os.environ, TMPDIR=str(tmp_path), ARPA_DATA_DIR=str(tmp_path / "data"))
    child = subprocess.Popen(
        [sys.executable, "-c", KILLED_PARENT.format(setup=setup)],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        env=env,
    )
    with child.stdout:
        ids = next((line.split()[1:] for line in child.stdout if line.startswith("IDS")), [])
    child.kill()
    child.wait(timeout=10)
    assert ids, "the child did not start"
    return ids


def test_a_killed_parent_leaves_no_meshcat_server(tmp_path):
    setup = "from arpa.viz import ArmView\nview = ArmView(live=True)\nids = [view.vis.window.server_proc.pid]"
    (pid,) = map(int, killed_parent(setup, tmp_path))
    assert wait_gone(lambda: alive(pid)), f"meshcat server {pid} outlived its parent"


@pytest.mark.firmware
def test_a_killed_parent_leaves_no_simulator_and_no_folder(tmp_path):
    from arpa.firmware import missing_tools

    if missing_tools():
        pytest.skip(f"firmware tools missing: {missing_tools()}")
    setup = (
        "from arpa.firmware import simulated\ncontext = simulated()\nsim = context.__enter__()\n"
        "ids = [sim.log_path.parent]"
    )
    (folder,) = killed_parent(setup, tmp_path)
    assert folder.startswith(str(tmp_path / "arpa_sim_"))
    assert wait_gone(lambda: processes_using(folder)), "the simulator outlived its parent"
    assert wait_gone(lambda: os.path.exists(folder)), f"{folder} outlived its parent"


@pytest.mark.parametrize("where", ["folder", "under a file", "/dev/full"])
def test_a_bad_records_destination_fails_before_the_first_cycle(tmp_path, capsys, where):
    from arpa.cli import main

    (tmp_path / "file").write_text("")
    dest = {"folder": tmp_path, "under a file": tmp_path / "file" / "run.jsonl", "/dev/full": "/dev/full"}[
        where
    ]
    out = tmp_path / "out"
    assert main(["demo", "--target", "0.12", "0.04", "--json", str(dest), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("arpa demo: ") and err.count("\n") == 1 and "Traceback" not in err
    assert not (out / "replay.html").exists()  # nothing ran


HOST = """
import sys, time
from arpa.demo import WATCHDOG_S
from arpa.hardware import SerialArm
arm = SerialArm(sys.argv[1], "arpa2018", watchdog=WATCHDOG_S)  # as the demo connects
arm.move_to([0.8, 0.3, 0.5, 0.4, 0.2], duration=6.0)
print("moving", flush=True)
time.sleep(60)
"""


@pytest.mark.firmware
def test_a_host_that_dies_mid_move_leaves_the_arm_holding_not_finishing_the_move(firmware):
    """The demo's watchdog: SIGKILL the program while a 6 s move is under way; within the watchdog time the
    firmware holds the arm where it is, short of the move's target."""
    from arpa.demo import WATCHDOG_S

    host = subprocess.Popen([sys.executable, "-c", HOST, firmware.port], stdout=subprocess.PIPE, text=True)
    try:
        assert host.stdout.readline().strip() == "moving"
        time.sleep(0.5)
        host.kill()
    finally:
        host.wait(timeout=10)
        host.stdout.close()
    firmware.wait(WATCHDOG_S + 0.5)
    target = command_pulses(load_arm("arpa2018"), [0.8, 0.3, 0.5, 0.4, 0.2])
    held = held_pulses(firmware, seconds=2.0)  # unchanged for 2 s: holding
    assert np.abs(held - target).max() > 100  # far short of where the move was going
