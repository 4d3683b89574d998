"""Faults fed to the calibrator (``python -m tools.calibrate``) and its synthetic-recording CLI.

Each test injects one fault into a copy of one short synthetic recording (a Go1 on the stand with
dry friction on FR_calf_joint, 5 s, generated once per module) and records how the calibrator
answered. Only the outlier case runs the whole pipeline; its result is reused for the rerun case.
"""

from __future__ import annotations

import pytest

DURATION_S = 5.0  # 2,500 joint states at 500 Hz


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

