"""File formats of legged_lab: MCAP recordings and exported ONNX policies.

* :mod:`legged_lab.io.recording` reads and writes recordings (``docs/formats/recording.md``).
* :mod:`legged_lab.io.policy_export` writes and reads ONNX policies (``docs/formats/policy.md``).

The policy functions are imported lazily so that reading a recording does not import torch.
"""

from legged_lab.io.recording import (
    BasePoses,
    ImuSamples,
    JointCommands,
    JointStates,
    Recording,
    RecordingError,
    RecordingWriter,
    read_recording,
    write_recording,
)

__all__ = [
    "BasePoses",
    "ImuSamples",
    "JointCommands",
    "JointStates",
    "Recording",
    "RecordingError",
    "RecordingWriter",
    "read_recording",
    "write_recording",
    "export_policy_onnx",
    "read_policy_metadata",
    "load_onnx_policy",
]

_POLICY_NAMES = ("export_policy_onnx", "read_policy_metadata", "load_onnx_policy")


def __getattr__(name: str):
    if name in _POLICY_NAMES:
        from legged_lab.io import policy_export

        return getattr(policy_export, name)
    raise AttributeError(f"module 'legged_lab.io' has no attribute {name!r}")
