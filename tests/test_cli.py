"""The command line: bad options are refused with a message (status 1), and --json - prints only JSON."""

import json
import subprocess
import sys

import pytest

from arpa.cli import main


@pytest.mark.parametrize(
    "argv, message",
    [
        (["demo", "--target", "nan", "0.1"], "--target needs two finite numbers"),
        (["demo", "--target", "0.1"], "expected 2 arguments"),
        (["demo", "--count", "0"], "--count must be at least 1"),
        (["demo", "--dwell", "-1"], "--dwell must be zero or more"),
        (["fly"], "invalid choice"),
    ],
)
def test_bad_options_exit_1_with_the_reason(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 1
    assert message in capsys.readouterr().err


def test_unknown_arm_is_a_clear_error_not_a_traceback(capsys):
    assert main(["demo", "--arm", "nosucharm"]) == 1
    err = capsys.readouterr().err
    assert "unknown arm 'nosucharm'" in err and "Traceback" not in err


def test_json_to_stdout_is_only_json(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "arpa", "demo", "--target", "0.30", "0.10", "--json", "-", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=300,
    )
    assert out.returncode == 2, out.stderr  # out of reach: refused
    (record,) = json.loads(out.stdout)
    assert record["moved"] is False and "out of reach" in record["reason"]
