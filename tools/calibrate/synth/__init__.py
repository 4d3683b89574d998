"""Synthetic ground truth for the calibrator: Go1 recordings with known hidden effects.

THE INDEPENDENT ORACLE. This package implements the motor driver and every effect of the contract
a second time on purpose (plain MuJoCo, numpy): it must not import ``legged_lab.actuators``,
``legged_lab.effects``, ``legged_lab.calibration``, ``legged_lab.sim`` or the calibrator, so that it
cannot share their bugs. ``tests/calibrate/test_oracle.py`` checks both that it stays independent
and that it agrees with the library's implementation on the same inputs.

- ``effects``: the hidden effects of the calibrator contract, as applied here;
- ``excitation``: command programs on the stand and on the floor;
- ``generate``: ``simulate``, ``generate(case, path, ...)``, ``generate_case(case, out_dir, ...)``;
- ``cases``: the named benchmark (``CASES``, ``get_case``).

CLI: ``python -m tools.calibrate.synth --list`` / ``--case NAME --out X.mcap`` / ``--case NAME --out-dir DIR``.
"""

from .cases import CASES, HIGH_NOISE, NO_NOISE, NOISE, Noise, SynthCase, get_case
from .effects import EFFECT_TYPES, Effect, effect_from_dict
from .excitation import Excitation, Segment
from .generate import generate, generate_case, simulate

__all__ = [
    "CASES",
    "EFFECT_TYPES",
    "Effect",
    "Excitation",
    "HIGH_NOISE",
    "NOISE",
    "NO_NOISE",
    "Noise",
    "Segment",
    "SynthCase",
    "effect_from_dict",
    "generate",
    "generate_case",
    "get_case",
    "simulate",
]
