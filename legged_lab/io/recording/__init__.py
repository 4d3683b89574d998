"""Read and write legged_lab recordings: MCAP files, format version 1.

The format is documented in ``docs/formats/recording.md``; this package follows it exactly
and rejects anything else with a :class:`RecordingError` that names the file, the topic, the
message index and the field, and says what was expected.

A recording holds, on one clock:

* ``/joint_states`` (required): measured joint position (rad), velocity (rad/s), effort (N·m).
* ``/joint_commands`` (required): commanded position, velocity, feedforward torque ``tau_ff``,
  ``kp`` (N·m/rad) and ``kd`` (N·m·s/rad), as sent to the drivers.
* ``/imu`` (optional): body-frame orientation, angular velocity (rad/s), linear acceleration
  (m/s²).
* ``/base_pose`` (optional): world-frame base position (m) and orientation.

plus one metadata record ``legged_lab.recording`` (robot, setup, control, ...).

Two encodings are read and written: JSON (profile ``""``, ``jsonschema`` schemas, ``json``
messages) and ROS 2 (profile ``ros2``, ``ros2msg`` schemas embedded in the file, ``cdr``
messages). The reader picks the decoder per channel, so one file may even mix them.

Quaternions are **w x y z** in memory everywhere in this package; the files store them as
``{x, y, z, w}`` objects / ``geometry_msgs/Quaternion``, as the format says.

Modules, in the order a read passes through them:

* :mod:`.spec`: the format's constants (metadata values, topics, message types, fields).
* :mod:`.mcap_scan`: one linear pass over the MCAP records (faster per message than the
  ``mcap`` library's reader), with every length bounded by the file and every CRC verified.
* :mod:`.metadata`: the ``legged_lab.recording`` metadata record, parsed and built.
* :mod:`.codec`: the decoder of each channel, chosen by its encodings and embedded schema.
* :mod:`.schema`: the embedded schemas, and the ros2msg layout parser that decides whether
  the fast CDR codec of :mod:`.cdr` applies (the generic ``mcap_ros2`` decoder reads one float
  at a time).
* :mod:`.validate`: per-message checks and the vectorised conversion to float64 arrays.
* :mod:`.reader`: :func:`read_recording`.
* :mod:`.writer`: :class:`RecordingWriter` and :func:`write_recording` (``mcap`` library).
* :mod:`.data` and :mod:`.errors`: the dataclasses and :class:`RecordingError`.

Speed: a 60 s recording at 500 Hz holds 30 000 messages per topic;
``experiments/recording_read`` measures the full read.
"""

from legged_lab.io.recording.data import BasePoses, ImuSamples, JointCommands, JointStates, Recording
from legged_lab.io.recording.errors import RecordingError
from legged_lab.io.recording.reader import read_recording
from legged_lab.io.recording.schema import JSON_SCHEMAS, ROS2_SCHEMAS
from legged_lab.io.recording.spec import CONTROLS, FORMAT_VERSION, METADATA_NAME, SETUPS, TOPIC_TYPES
from legged_lab.io.recording.writer import RecordingWriter, write_recording

__all__ = [
    "RecordingError",
    "JointStates",
    "JointCommands",
    "ImuSamples",
    "BasePoses",
    "Recording",
    "read_recording",
    "write_recording",
    "RecordingWriter",
    "FORMAT_VERSION",
    "METADATA_NAME",
    "SETUPS",
    "CONTROLS",
    "TOPIC_TYPES",
    "ROS2_SCHEMAS",
    "JSON_SCHEMAS",
]
