"""play record= faults: a killed play, command stamps, a policy that returns NaN."""

from __future__ import annotations

import contextlib
import io
import os
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import torch

import legged_lab.play as play_module
from legged_lab.io.recording import RecordingError, read_recording
from legged_lab.play import main as play_main
from legged_lab.play import play
from legged_lab.runner import load_run_cfg

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BASE = ["task=velocity-go1", "device=cpu", "env.num_envs=1"]


def _wait_for_chunks(proc: subprocess.Popen, path: str, chunks: int, timeout: float) -> int:
    """Wait until the file has grown ``chunks`` times (each flush adds a chunk); its last size."""
    sizes, end = [0], time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None and len(sizes) <= chunks:
        size = os.path.getsize(path) if os.path.exists(path) else 0
        if size > sizes[-1]:
            sizes.append(size)
        time.sleep(0.2)
    return sizes[-1]


def _play_until_signal(out: str, signum: int) -> tuple[int, subprocess.Popen]:
    """A recording play in its own process, sent ``signum`` once two chunks reached the file: the
    file's size by then, and the finished process."""
    proc = subprocess.Popen([sys.executable, "-m", "legged_lab.play", *BASE, "policy=random", "steps=100000",
                             f"record={out}"], cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        size = _wait_for_chunks(proc, out, chunks=2, timeout=150)
    finally:
        proc.send_signal(signum)
        proc.wait(timeout=60)
    return size, proc


def test_play_stopped_by_sigterm_closes_its_recording(fault, tmp_path):
    out = str(tmp_path / "terminated.mcap")
    size, proc = _play_until_signal(out, signal.SIGTERM)
    stderr = proc.stderr.read()
    if not size:
        fault.record("data_lost", f"no chunk reached the file before SIGTERM: {stderr[-300:]!r}")
    if "Traceback" in stderr:
        fault.record("traceback", stderr[-300:])
    try:
        rec = read_recording(out)  # closed properly: readable whole, no recovery needed
    except RecordingError as e:
        fault.record("data_lost", f"SIGTERM left a file that needs recovery or is lost: {e}")
    T = len(rec.joint_states.time)
    fault.check(proc.returncode != 0 and T >= 2 and os.path.getsize(out) >= size, "data_lost",
                f"exit {proc.returncode}, {T} states in a closed file of {os.path.getsize(out)} bytes")


def test_play_killed_by_sigkill_leaves_a_recoverable_recording(fault, tmp_path):
    out = str(tmp_path / "killed.mcap")
    size, proc = _play_until_signal(out, signal.SIGKILL)
    if not size:
        fault.record("data_lost", f"no chunk reached the file before the kill: {proc.stderr.read()[-300:]!r}")
    try:
        read_recording(out)
        fault.record("silent_wrong", "a cut-off file was read without recover=True and without a word")
    except RecordingError as e:
        refused = str(e)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rec = read_recording(out, recover=True)
    except (RecordingError, TypeError) as e:
        fault.record("data_lost", f"the cut-off recording cannot be read: {e}")
    said = " ".join(str(w.message) for w in caught)
    dt = 0.004  # go1's physics step, s: the states are stamped at the end of each step
    T = len(rec.joint_states.time)
    ok = ("recover=True" in refused and "cut off" in said and out in said and T >= 2
          and np.allclose(rec.joint_states.time, dt * np.arange(1, T + 1), rtol=0, atol=1e-9)
          and np.isfinite(rec.joint_states.position).all())
    fault.check(ok, "data_lost", f"{T} states recovered from {size} bytes; warning: {said[:200]}")


def test_commands_are_stamped_when_they_are_applied(fault, tmp_path):
    """Command k is applied from the physics step that starts at k * control_dt; state j is
    stamped at the end of physics step j, j * physics_dt."""
    out = tmp_path / "stamps.mcap"
    play(load_run_cfg([*BASE, "policy=random", "steps=4", f"record={out}"]))
    rec = read_recording(out)
    physics_dt, decimation = 0.004, 5
    commands = rec.joint_commands.time
    states = rec.joint_states.time
    want_commands = physics_dt * decimation * np.arange(4)
    ok = (np.allclose(commands, want_commands, rtol=0, atol=1e-9)
          and np.allclose(states, physics_dt * np.arange(1, 21), rtol=0, atol=1e-9))
    fault.check(ok, "silent_wrong", f"command stamps {commands.tolist()}, expected {want_commands.tolist()}",
                good_category="recovered")


def _nan_policy(cfg, env):
    return lambda obs: torch.full((env.num_envs, env.num_actions), float("nan"), device=env.device)


def test_nan_policy_fails_play_and_leaves_no_recording(fault, tmp_path, monkeypatch):
    monkeypatch.setattr(play_module, "_policy", _nan_policy)
    out = tmp_path / "nan.mcap"
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = play_main([*BASE, "policy=zero", "steps=3", f"record={out}"])
    except Exception as e:  # noqa: BLE001
        left = f"; left {out.stat().st_size} bytes at {out}" if out.exists() else ""
        fault.record("traceback", f"{type(e).__name__}: {e}{left}")
    text = err.getvalue()
    if out.exists():
        fault.record("data_lost",
                     f"exit {code}: left a {out.stat().st_size}-byte file that blocks a rerun: {text}")
    ok = code == 2 and "error: policy:" in text and "non-finite actions" in text and "removed" in text
    fault.check(ok, "silent_wrong", f"exit {code}: {text[-300:]}", good_category="clear_error")


def test_nan_policy_fails_play_without_a_recording(fault, monkeypatch):
    monkeypatch.setattr(play_module, "_policy", _nan_policy)
    fault.expect_cli_error(play_main, [*BASE, "policy=zero", "steps=3"], "policy:", "non-finite actions",
                           "first at step 0")
