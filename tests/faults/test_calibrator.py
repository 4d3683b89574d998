"""Faults fed to the calibrator (``python -m tools.calibrate``) and its synthetic-recording CLI."""

from __future__ import annotations

import pytest


@pytest.mark.parametrize("duration", ["nan", "inf"])
def test_synth_duration_not_finite(fault, tmp_path, duration):
    from tools.calibrate.synth.__main__ import main

    fault.expect_cli_error(main, ["--case", "null", "--out", str(tmp_path / "x.mcap"), "--duration", duration],
                           "--duration", duration)
