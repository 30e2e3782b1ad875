"""Shared test fixtures. Append new fixtures below; keep each one small and generic."""

import os
import signal
from pathlib import Path

import pytest


def _parents() -> dict[int, int]:
    """Parent PID of every running process."""
    parents = {}
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            parents[int(proc.name)] = int((proc / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
    return parents


def _meshcat_servers() -> set[int]:
    """PIDs of the meshcat server processes (python -m meshcat.servers.zmqserver) started by this test
    process or its children, so that other programs' servers on the same machine are left alone."""
    parents, me, pids = _parents(), os.getpid(), set()
    for pid in parents:
        ancestor, hops = parents.get(pid), 0
        while ancestor not in (None, 0, 1, me) and hops < 64:
            ancestor, hops = parents.get(ancestor), hops + 1
        try:
            if ancestor == me and b"meshcat.servers.zmqserver" in Path(f"/proc/{pid}/cmdline").read_bytes():
                pids.add(pid)
        except OSError:
            continue
    return pids


@pytest.fixture(scope="session", autouse=True)
def no_meshcat_server_left():
    """Fail the suite if a test leaves a meshcat server running (and stop the leftovers)."""
    before = _meshcat_servers()
    yield
    left = _meshcat_servers() - before
    for pid in left:
        try:
            os.kill(pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
    assert not left, f"meshcat server processes left running after the tests: {sorted(left)} (now terminated)"


CLONE = Path(__file__).resolve().parents[1]  # the clone these tests belong to: its firmware/, urdf/, data/


@pytest.fixture(scope="session", autouse=True)
def user_folders_in_a_temporary_folder(tmp_path_factory):
    """Tests write no file into the user's data and cache folders, and find the clone's firmware sources
    even when they run against an installed package from another folder."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ARPA_DATA_DIR", str(tmp_path_factory.mktemp("arpa_data")))
        mp.setenv("ARPA_CACHE_DIR", str(tmp_path_factory.mktemp("arpa_cache")))
        mp.setenv("ARPA_FIRMWARE_DIR", os.environ.get("ARPA_FIRMWARE_DIR") or str(CLONE / "firmware"))
        yield


def pytest_report_header(config):
    """Say which copy of the package the tests import (the clone's, or an installed one)."""
    import arpa

    return f"arpa package under test: {Path(arpa.__file__).parent}"


@pytest.fixture
def judge(capsys):
    """judge(check, answer, leaks=()) -> (passed, printed): run an exercise check on an answer,
    capture what it printed, and fail the test if any of the expected values in leaks (numbers or strings)
    appears in it."""

    def run(check, answer, leaks=()):
        passed = check(answer)
        printed = capsys.readouterr().out
        for value in leaks:
            texts = [value] if isinstance(value, str) else [f"{value:.{k}f}" for k in (2, 3, 4, 6)]
            for text in texts:
                assert text not in printed, f"the check printed an expected value ({text}): {printed}"
        return passed, printed

    return run


@pytest.fixture(scope="module")
def rig():
    """(twin, its camera, a table calibration made by the lesson-06 procedure in the twin), one per module."""
    from arpa.camera import TwinCamera
    from arpa.demo import REFERENCE_XY, calibrate_in_twin
    from arpa.sim import Twin

    twin = Twin("arpa2018")
    camera = TwinCamera(twin)
    marker = twin.add_marker(REFERENCE_XY[0])
    calibration, report = calibrate_in_twin(twin, camera, marker)
    assert report.passed
    twin.remove_marker(marker)
    yield twin, camera, calibration
    twin.close()


@pytest.fixture
def home_rig(rig):
    """The module's rig with its twin cleared for one test: no markers, at home, its trajectory empty."""
    twin = rig[0]
    for marker in list(twin.markers):
        twin.remove_marker(marker)
    twin.move_to(twin.model.home)
    twin.wait_until_still()
    twin.trajectory.clear()
    return rig


@pytest.fixture
def edited_arm_file(tmp_path):
    """edit(old, new): a copy of the shipped arpa2018 arm file with its first `old` replaced by `new` (the
    text must be there), written to tmp_path; returns its path."""
    from arpa.model import load_arm

    def edit(old: str, new: str):
        text = load_arm("arpa2018").source.read_text()
        assert old in text
        path = tmp_path / "edited.toml"
        path.write_text(text.replace(old, new, 1))
        return path

    return edit
