"""Small valid recordings for the recording fault tests, and an exact comparison of two reads."""

from __future__ import annotations

import numpy as np

from legged_lab.io.recording import BasePoses, ImuSamples, JointCommands, JointStates, Recording

NAMES = ["FL_hip", "FL_thigh", "FL_calf", "FR_hip", "FR_thigh", "FR_calf"]
TOPIC_FIELDS = {
    "joint_states": ("time", "position", "velocity", "effort"),
    "joint_commands": ("time", "position", "velocity", "effort", "kp", "kd"),
    "imu": ("time", "orientation", "angular_velocity", "linear_acceleration"),
    "base_pose": ("time", "position", "orientation"),
}


def make_recording(T: int = 30, seed: int = 0) -> Recording:
    """Every topic, seeded random float64 values, 500 Hz from t = 3.5 s."""
    rng = np.random.default_rng(seed)
    J = len(NAMES)
    t = 3.5 + 0.002 * np.arange(T)
    quat = rng.standard_normal((T, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    r = rng.standard_normal
    return Recording(
        robot="go1", setup="floating_base", control="joint_pd", joint_names=list(NAMES),
        joint_states=JointStates(t, r((T, J)), r((T, J)), r((T, J))),
        joint_commands=JointCommands(t + 0.001, r((T, J)), r((T, J)), r((T, J)), r((T, J)), r((T, J))),
        imu=ImuSamples(t + 0.0003, quat, r((T, 3)), r((T, 3))),
        base_pose=BasePoses(t[::2] + 0.0001, r(((T + 1) // 2, 3)), quat[::2]),
        description="fault test",
    )


def prefix_of(part: Recording, whole: Recording) -> bool:
    """True if every topic of ``part`` holds the first samples of ``whole``'s, bit for bit."""
    for topic, fields in TOPIC_FIELDS.items():
        a, b = getattr(part, topic), getattr(whole, topic)
        if a is None:
            continue
        if b is None:
            return False
        n = len(a.time)
        for f in fields:
            x, y = getattr(a, f), getattr(b, f)[:n]
            if x.shape != y.shape or not np.array_equal(x, y):
                return False
    return part.joint_names == whole.joint_names and part.robot == whole.robot


def same_values(a: Recording, b: Recording) -> bool:
    """True if ``a`` and ``b`` hold the same samples, bit for bit, and the same metadata."""
    for topic in TOPIC_FIELDS:
        x, y = getattr(a, topic), getattr(b, topic)
        if (x is None) != (y is None) or (x is not None and len(x.time) != len(y.time)):
            return False
    return (prefix_of(a, b) and a.setup == b.setup and a.control == b.control
            and a.description == b.description)


def write_json_topics(path, topics: dict[str, list[tuple[int, dict]]]) -> str:
    """A JSON recording written with the raw mcap writer: {topic: [(time ns, message)]}."""
    import json

    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="fault test")
        w.add_metadata("legged_lab.recording", {"format_version": "1", "robot": "go1",
                                                 "setup": "floating_base", "control": "joint_pd"})
        channels = {t: w.register_channel(t, "json", w.register_schema(t, "jsonschema", b"{}"))
                    for t in topics}
        items = sorted((ns, t, m) for t, msgs in topics.items() for ns, m in msgs)
        for ns, t, m in items:
            w.add_message(channels[t], log_time=ns, data=json.dumps(m).encode(), publish_time=ns)
        w.finish()
    return str(path)


def joint_msg(ns: int, names: list[str], fields: tuple[str, ...]) -> dict:
    """A joint message at ``ns`` with values 0, 1, 2, ... in each of ``fields``."""
    msg = {"header": {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}}, "name": list(names)}
    for k, f in enumerate(fields):
        msg[f] = [float(k * 10 + i) for i in range(len(names))]
    return msg


def rechunk(src, dst, chunk_size: int = 4096) -> None:
    """Copy an MCAP file record by record with the raw mcap writer, in chunks of ``chunk_size``
    bytes: a file of many chunks, whatever writer made ``src``."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(src, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        metadata = list(reader.iter_metadata())
        messages = list(reader.iter_messages(log_time_order=False))
    with open(dst, "wb") as f:
        w = Writer(f, chunk_size=chunk_size)
        w.start(profile=header.profile, library="fault test rechunk")
        for m in metadata:
            w.add_metadata(m.name, m.metadata)
        schemas, channels = {}, {}
        for schema, channel, message in messages:
            if schema.id not in schemas:
                schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = w.register_channel(channel.topic, channel.message_encoding,
                                                          schemas[schema.id])
            w.add_message(channels[channel.id], log_time=message.log_time, data=message.data,
                          publish_time=message.publish_time)
        w.finish()
