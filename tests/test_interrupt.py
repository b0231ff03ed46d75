"""Ctrl-C at a terminal: each verb stops with one clean line and exit code
130, no traceback (from the program or from a campaign's worker processes).

The command line runs in a subprocess whose stderr is a pseudo-terminal of
100 columns (so the progress bars draw, as for a user), in its own process
group; SIGINT goes to the whole group, as a terminal's Ctrl-C does, once
the progress bar shows that simulating has started. Every wait is bounded.
"""

import fcntl
import os
import pty
import re
import select
import signal
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import pytest
from test_cli import SCENARIO as CLI_SCENARIO

ROOT = Path(__file__).resolve().parents[1]

# test_cli's short scenario, made long enough to be interrupted.
SCENARIO = re.sub(r"^duration: .*$", "duration: 60.0", CLI_SCENARIO,
                  flags=re.MULTILINE)

CAMPAIGN = """\
description: interrupt test campaign
scenario: {scenario}
draws: 12
seed: 3
dimensions:
  - {{name: robot.mismatch.mass_scale, range: [0.8, 1.2]}}
controllers: [rdac]
duration: {duration}
"""


def _interrupt(args, cwd, started, timeout=240.0):
    """Runs ``python -m rsdac_drake ARGS`` with stderr on a terminal, sends
    SIGINT to its process group once ``started(stderr so far)`` is true,
    and returns (exit code, stderr text, seconds from SIGINT to exit).
    Fails if it has not started after ``timeout`` s or has not exited 60 s
    after the SIGINT (then the group is killed)."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-m", "rsdac_drake", *args], cwd=cwd, env=env,
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=slave,
        start_new_session=True)
    os.close(slave)
    text, sent, deadline = b"", None, time.monotonic() + timeout
    try:
        while True:
            ready, _, _ = select.select([master], [], [], 0.1)
            if ready:
                try:
                    chunk = os.read(master, 65536)
                except OSError:  # the terminal's other end is closed
                    chunk = b""
                if not chunk:
                    break
                text += chunk
            elif proc.poll() is not None:
                break
            if sent is None and started(text.decode(errors="replace")):
                os.killpg(proc.pid, signal.SIGINT)
                sent, deadline = time.monotonic(), time.monotonic() + 60.0
            if time.monotonic() > deadline:
                pytest.fail(("no exit 60 s after SIGINT" if sent else
                             f"not started after {timeout} s") + ": "
                            + text.decode(errors="replace")[-2000:])
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        os.close(master)
    assert sent is not None, ("finished before it was interrupted: "
                              + text.decode(errors="replace")[-2000:])
    return (proc.returncode, text.decode(errors="replace"),
            time.monotonic() - sent)


def _simulated_seconds(text):
    """The largest simulated time a run's progress bar shows."""
    times = re.findall(r"\|\s*([0-9.]+) / [0-9.]+ s", text)
    return max(map(float, times), default=0.0)


@pytest.fixture
def scenario_file(tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text(SCENARIO, encoding="utf-8")
    return path


@pytest.mark.parametrize("verb", ["run", "compare"])
def test_ctrl_c_stops_run_and_compare_with_one_line(verb, scenario_file,
                                                    tmp_path):
    out = tmp_path / "out"
    code, err, _ = _interrupt(
        [verb, str(scenario_file), "--out", str(out)], tmp_path,
        lambda text: _simulated_seconds(text) > 0.05)
    assert code == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    lines = [line for line in err.replace("\r", "\n").splitlines()
             if line.strip() and "|" not in line]
    assert lines == ["rsdac-drake: interrupted; no results were written "
                     "(an existing --out folder is left as it was)"], err
    assert not out.exists()


def test_ctrl_c_stops_a_campaign_on_two_local_workers(scenario_file,
                                                      tmp_path):
    campaign = tmp_path / "c.yaml"
    campaign.write_text(CAMPAIGN.format(scenario=scenario_file.name,
                                        duration=1.0), encoding="utf-8")
    out = tmp_path / "camp"

    def started(text):
        # At least one draw has finished (the others are on the workers).
        done = re.findall(r"\| *(\d+)/12 draws", text)
        return bool(done) and int(done[-1]) >= 1

    code, err, seconds = _interrupt(
        ["campaign", str(campaign), "--workers", "2", "--out", str(out)],
        tmp_path, started)
    assert code == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    lines = [line for line in err.replace("\r", "\n").splitlines()
             if line.strip() and "draws" not in line]
    assert len(lines) == 1, err
    match = re.fullmatch(
        r"interrupted: (\d+) runs are in (.*)/runs\.parquet; run the same "
        r"command with --resume to finish", lines[0])
    assert match and Path(match.group(2)) == out, err
    import pandas as pd
    frame = pd.read_parquet(out / "runs.parquet")
    assert 1 <= len(frame) == int(match.group(1)) < 12
    assert seconds < 30.0
