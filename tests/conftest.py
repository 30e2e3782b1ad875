"""Shared test fixtures. Append new fixtures below; keep each one small and generic."""

import os
import signal
from pathlib import Path

import pytest


def _meshcat_servers() -> set[int]:
    """PIDs of running meshcat server processes (python -m meshcat.servers.zmqserver)."""
    pids = set()
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            if b"meshcat.servers.zmqserver" in (proc / "cmdline").read_bytes():
                pids.add(int(proc.name))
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
