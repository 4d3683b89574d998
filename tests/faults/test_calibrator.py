"""Faults fed to the calibrator (``python -m tools.calibrate``) and its synthetic-recording CLI.

Each test injects one fault into a copy of one short synthetic recording (a Go1 on the stand with
dry friction on FR_calf_joint, 5 s, generated once per module) and records how the calibrator
answered. Only the outlier case runs the whole pipeline; its result is reused for the rerun case.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import torch

from legged_lab.io import read_recording, write_recording

# The reduced budgets of tests/calibrate/test_pipeline.py: enough to find one effect in seconds.
SMALL = dict(seg_len=250, n_fit_segments=8, n_screen_segments=4, n_cma_segments=4, n_holdout_segments=10,
             cma_popsize=6, cma_maxiter=5, top_candidates=1, max_effects=1, chunk=32, floating_scale=1.0)
DURATION_S = 5.0  # 2,500 joint states at 500 Hz
OUTLIER_INDEX, OUTLIER_JOINT, OUTLIER_VALUE = 1200, "FR_calf_joint", 1e6


def _quiet(_msg):
    pass


def _calibrate(fit, holdout=None, robot=None):
    from tools.calibrate.diagnose import Options, calibrate

    with torch.no_grad():
        return calibrate([str(p) for p in fit], None if holdout is None else [str(p) for p in holdout], robot,
                         Options(**SMALL), log=_quiet)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("calib_faults")


@pytest.fixture(scope="module")
def clean(folder):
    """The clean recording (its calibration finds the friction: tests/calibrate/test_pipeline.py)."""
    from tools.calibrate.synth.cases import get_case
    from tools.calibrate.synth.generate import generate

    path = folder / "friction.mcap"
    generate(get_case("coulomb_friction"), path, DURATION_S)
    return path


def _variant(clean, name: str, edit) -> str:
    rec = read_recording(clean)
    edit(rec)
    path = clean.parent / name
    write_recording(path, rec)
    return str(path)


@pytest.fixture(scope="module")
def outlier_run(clean):
    """The calibration of a copy with one measured position of 1e6 rad."""

    def edit(rec):
        rec.joint_states.position[OUTLIER_INDEX, rec.joint_names.index(OUTLIER_JOINT)] = OUTLIER_VALUE

    return _calibrate([_variant(clean, "outlier.mcap", edit)])


def test_commands_on_another_clock(fault, clean):
    """/joint_commands stamped 100 s later than /joint_states: no overlap at all."""

    def edit(rec):
        rec.joint_commands.time = rec.joint_commands.time + 100.0

    path = _variant(clean, "commands_late.mcap", edit)
    fault.expect_error(lambda: _calibrate([path]), "commands_late.mcap", "/joint_commands", "/joint_states",
                       "112.5", "12.5")


def test_commands_lag_implausible(fault, clean):
    """/joint_commands 0.4 s late: the streams still overlap (92 %), but the joints move before
    the commands that are supposed to move them."""

    def edit(rec):
        rec.joint_commands.time = rec.joint_commands.time + 0.4

    path = _variant(clean, "commands_lag.mcap", edit)
    fault.expect_error(lambda: _calibrate([path]), "commands_lag.mcap", "/joint_commands", "/joint_states", "lag")


def test_outlier_excluded_and_listed(fault, outlier_run, tmp_path):
    """One finite outlier among 2,500 joint states: the friction of the clean copy is still found,
    and diagnosis.json and report.md list the excluded sample."""
    from tools.calibrate.io import write_outputs

    paths = write_outputs(outlier_run, tmp_path)
    d = json.loads(paths["diagnosis"].read_text())
    found = [(e["type"], e["joints"]) for e in d["effects"]]
    listed = [s for s in d.get("excluded_samples", []) if s["topic"] == "/joint_states"
              and s["index"] == OUTLIER_INDEX and s["joint"] == OUTLIER_JOINT and s["value"] == OUTLIER_VALUE]
    report = paths["report"].read_text()
    in_report = f"| /joint_states | {OUTLIER_INDEX} |" in report
    ok = found == [("coulomb_friction", [OUTLIER_JOINT])] and len(listed) == 1 and in_report
    fault.check(ok, "silent_wrong", f"effects {found}; excluded {d.get('excluded_samples')}; in report {in_report}")


def test_rerun_removes_previous_figures(fault, outlier_run, tmp_path):
    """A rerun into the folder of a previous run whose worst joints were others: no figure of the
    old run stays beside the new report, and the user's own files stay."""
    from tools.calibrate.io import write_outputs

    write_outputs(outlier_run, tmp_path)
    joints = outlier_run.extra["joint_names"]
    for j in joints:  # the previous run's figures for every joint
        (tmp_path / f"traces_{j}.png").write_bytes(b"previous run")
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "photo.png").write_bytes(b"mine")
    write_outputs(outlier_run, tmp_path)
    report = (tmp_path / "report.md").read_text()
    stale = [p.name for p in tmp_path.glob("traces_*.png") if p.name not in report or
             p.read_bytes() == b"previous run"]
    kept = (tmp_path / "notes.txt").exists() and (tmp_path / "photo.png").exists()
    if not kept:
        fault.record("data_lost", f"user files removed: {sorted(p.name for p in tmp_path.iterdir())}")
    fault.check(not stale, "silent_wrong", f"figures of the previous run left beside the report: {stale}")


def test_unknown_joint(fault, clean):
    """Every message names one more joint than the model has."""

    def edit(rec):
        rec.joint_names = rec.joint_names + ["tail_joint"]
        for part in (rec.joint_states, rec.joint_commands):
            for key, value in vars(part).items():
                if key != "time":
                    setattr(part, key, np.concatenate([value, np.zeros((len(value), 1))], axis=1))

    path = _variant(clean, "extra_joint.mcap", edit)
    fault.expect_error(lambda: _calibrate([path]), "extra_joint.mcap", "tail_joint", "FR_calf_joint")


def test_positions_in_degrees(fault, clean):
    """Every measured position in degrees: far beyond the model's joint ranges in every message."""

    def edit(rec):
        rec.joint_states.position = np.degrees(rec.joint_states.position)

    path = _variant(clean, "degrees.mcap", edit)
    fault.expect_error(lambda: _calibrate([path]), "degrees.mcap", "/joint_states", "'position'", "limits")


def test_same_path_as_fit_and_holdout(fault, clean):
    fault.expect_error(lambda: _calibrate([clean], [clean]), "friction.mcap", "holdout")


def test_same_content_as_fit_and_holdout(fault, clean):
    copy = clean.parent / "copy_of_friction.mcap"
    shutil.copyfile(clean, copy)
    fault.expect_error(lambda: _calibrate([clean], [copy]), "friction.mcap", "copy_of_friction.mcap", "holdout")


def test_robot_without_the_recorded_joints(fault, clean, tmp_path):
    """--robot spot on a Go1 recording: the message names spot and the joints it misses."""
    from tools.calibrate.__main__ import main

    fault.expect_cli_error(main, [str(clean), "--robot", "spot", "--out", str(tmp_path / "out"), "--quiet"],
                           "robot 'spot'", "fl_hx", "friction.mcap")


@pytest.mark.parametrize("duration", ["nan", "inf"])
def test_synth_duration_not_finite(fault, tmp_path, duration):
    from tools.calibrate.synth.__main__ import main

    fault.expect_cli_error(main, ["--case", "null", "--out", str(tmp_path / "x.mcap"), "--duration", duration],
                           "--duration", duration)


def test_out_that_cannot_be_written(fault, clean, monkeypatch):
    """/proc accepts os.access(W_OK) for root but no new entry: refused before the fitting. The
    fitting itself is replaced by a guard that fails loudly, so a late refusal costs no minutes."""
    import tools.calibrate.diagnose as diagnose
    from tools.calibrate.__main__ import main

    def started(*args, **kwargs):
        raise RuntimeError("the calibration started before --out was found unwritable")

    monkeypatch.setattr(diagnose, "calibrate", started)
    fault.expect_cli_error(main, [str(clean), "--out", "/proc/calibration_out", "--quiet"], "--out", "/proc/calibration_out")

