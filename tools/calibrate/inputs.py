"""Checks of the calibrator's recordings beyond their format (``docs/formats/recording.md``).

A recording can follow the format and still give a confident, wrong calibration. These checks
run once, on the recordings as read, before the data is resampled for the replay:

- each recording is given once: a holdout that is a fit recording (same resolved path or same
  bytes) would score the fit on its own data;
- every message names exactly the robot's joints (the format calls an unknown joint an error);
- ``/joint_commands`` and ``/joint_states`` are on one clock: the commands span at least
  ``MIN_COMMAND_COVERAGE`` of the joint states' time span, and where the commanded motion is
  clear enough to tell, the measured positions follow the commanded ones with a lag between
  ``-MAX_LEAD_S`` and ``MAX_LAG_S``;
- gross outliers (a glitched sample, a unit slip in one message) are left out: a message is
  dropped from its topic, and listed in ``excluded_samples``, when one of its values lies beyond
  the model's limits (a position ``LIMIT_MARGIN`` beyond the joint's range, a measured speed or
  torque ``LIMIT_FACTOR`` times the robot's limit), or, for positions and for commands, when it
  is an isolated value far outside the bulk of its column (quantile range; the local median of
  its neighbours). A topic with more than ``MAX_OUTLIER_SHARE`` of such messages is refused
  instead: then the recording or the model, not a glitch, is wrong.

Every refusal is an ``InputError`` that names the file, the topic or joint, and what was expected.
"""

from __future__ import annotations

import hashlib
import os

import numpy as np

MIN_COMMAND_COVERAGE = 0.9  # share of the joint states' time span that the commands must span
MAX_LAG_S = 0.6             # s, the slowest plausible response of a measured joint to its command (a loaded
                            # floating-base joint of the synthetic cases peaks at +0.27 s)
MAX_LEAD_S = 0.02           # s, measured motion may lead the commands by this much (resampling)
LAG_SEARCH_S = 1.0          # s, lags searched either way
MIN_CORRELATION = 0.5       # below this peak cross-correlation the lag is not judged
MIN_COMMAND_MOTION = 0.01   # rad, commanded position std of a joint whose lag is judged

LIMIT_MARGIN = 0.5          # rad beyond the model's joint range that a position may reach
LIMIT_FACTOR = 3.0          # measured speed / effort beyond this multiple of the robot's limit
OUTLIER_QUANTILE = 0.005    # the bulk of a column lies between this quantile and 1 minus it
RANGE_K = 2.0               # an outlier lies this many bulk widths (plus a floor) outside the bulk
FLOOR_SHARE = 0.1           # floor: this share of the robot's speed or torque limit, of its gains
LOCAL_HALF_WINDOW = 5       # messages either side in the local median
MAX_OUTLIER_SHARE = 0.01    # of a topic's messages

_FIELDS = {"/joint_states": ("position", "velocity", "effort"),
           "/joint_commands": ("position", "velocity", "effort", "kp", "kd")}


def _error(msg: str):
    from .diagnose import InputError  # diagnose imports this module

    return InputError(msg)


def check_recordings(recs, n_fit: int, robot, robot_asked: bool) -> list[dict]:
    """Refuse what cannot give a right calibration; drop gross outliers from ``recs`` in place.

    Args:
        recs: the Recordings as read, fit recordings first (``n_fit`` of them), then holdout.
        robot: the ``RobotCfg`` calibrated.
        robot_asked: the robot came from ``--robot``, not from the recordings' metadata.

    Returns:
        One dict per excluded value: ``file``, ``topic``, ``index`` (0-based message index in the
        topic, as in ``RecordingError``), ``time`` (s), ``field``, ``joint``, ``value``, ``reason``.
    """
    check_distinct([r.path for r in recs[:n_fit]], [r.path for r in recs[n_fit:]])
    limits = _joint_limits(robot)
    excluded = []
    for rec in recs:
        check_joints(rec, robot, robot_asked)
        excluded += exclude_outliers(rec, robot, limits)
        check_clock(rec)
    return excluded


def check_distinct(fit_paths: list[str], holdout_paths: list[str]) -> None:
    """Each recording once: no two given paths resolve to one file or hold the same bytes."""
    given = [(p, "fit") for p in fit_paths] + [(p, "holdout") for p in holdout_paths]
    seen: dict[tuple, tuple[str, str]] = {}
    for path, role in given:
        for key in (("path", os.path.realpath(path)), ("bytes", _digest(path))):
            if key in seen:
                other, other_role = seen[key]
                how = "is the same file as" if key[0] == "path" else "has the same content as"
                raise _error(f"{path} ({role} recording) {how} {other} ({other_role} recording); expected each "
                             "recording once: a holdout recording that was also fitted scores the fit on its own data")
            seen[key] = (path, role)


def _digest(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def check_joints(rec, robot, robot_asked: bool) -> None:
    """The recording's joints are exactly the robot's (order free)."""
    missing = [n for n in robot.joint_names if n not in rec.joint_names]
    unknown = [n for n in rec.joint_names if n not in robot.joint_names]
    if not missing and not unknown:
        return
    source = "--robot" if robot_asked else "the recording's metadata"
    if len(missing) == len(robot.joint_names):
        problem = f"names none of the joints of robot {robot.name!r} (from {source}): it has {rec.joint_names}"
    else:
        parts = [f"lacks joint(s) {missing}"] if missing else []
        parts += [f"names joint(s) {unknown} that the model does not have"] if unknown else []
        problem = " and ".join(parts)
    raise _error(f"{rec.path}: the recording (robot {rec.robot!r} in its metadata) {problem}; expected the joints "
                 f"of robot {robot.name!r} (from {source}): {list(robot.joint_names)}")


def check_clock(rec) -> None:
    """``/joint_commands`` and ``/joint_states`` on one clock: overlap and a plausible lag."""
    ts, tc = rec.joint_states.time, rec.joint_commands.time
    if len(ts) < 2:
        return  # no time span: the count check of load_recordings refuses it
    span = f"/joint_states spans {ts[0]:.3f} .. {ts[-1]:.3f} s and /joint_commands {tc[0]:.3f} .. {tc[-1]:.3f} s"
    overlap = min(ts[-1], tc[-1]) - max(ts[0], tc[0])
    coverage = overlap / max(ts[-1] - ts[0], 1e-9)
    if coverage < MIN_COMMAND_COVERAGE:
        raise _error(f"{rec.path}: {span}: they overlap for {max(overlap, 0.0):.3f} s "
                     f"({max(coverage, 0.0):.0%} of the joint states); expected both topics on one clock, the "
                     f"commands spanning at least {MIN_COMMAND_COVERAGE:.0%} of the joint states' time span")
    lag, corr = command_lag(rec)
    if lag is not None and not -MAX_LEAD_S <= lag <= MAX_LAG_S:
        raise _error(f"{rec.path}: the measured joint positions of /joint_states follow the commanded ones of "
                     f"/joint_commands with a lag of {lag:+.3f} s (cross-correlation {corr:.2f}; {span}); "
                     f"expected a lag between {-MAX_LEAD_S:+.3f} and {MAX_LAG_S:+.3f} s: are the topics "
                     "stamped on one clock?")


def command_lag(rec, dt: float = 0.002) -> tuple[float | None, float]:
    """(lag in s at which the measured positions best follow the commanded ones, peak normalized
    cross-correlation over the joints); lag None when the commands move too little to tell or the
    peak is below ``MIN_CORRELATION``."""
    js, jc = rec.joint_states, rec.joint_commands
    t0, t1 = max(js.time[0], jc.time[0]), min(js.time[-1], jc.time[-1])
    tk = np.arange(t0, t1, dt)
    max_shift = int(min(LAG_SEARCH_S, (t1 - t0) / 4) / dt)
    if max_shift < 1:
        return None, 0.0
    held = np.clip(np.searchsorted(jc.time, tk, side="right") - 1, 0, len(jc.time) - 1)
    cmd = jc.position[held]                                                        # (K, J)
    meas = np.stack([np.interp(tk, js.time, js.position[:, j]) for j in range(cmd.shape[1])], 1)
    moving = cmd.std(axis=0) > MIN_COMMAND_MOTION
    if not moving.any():
        return None, 0.0
    c = cmd[:, moving] - cmd[:, moving].mean(axis=0)
    m = meas[:, moving] - meas[:, moving].mean(axis=0)
    n = len(tk)
    size = 1 << int(np.ceil(np.log2(2 * n)))
    spec = np.conj(np.fft.rfft(c, size, axis=0)) * np.fft.rfft(m, size, axis=0)
    xc = np.fft.irfft(spec.sum(axis=1), size)                                      # xc[s] = sum c(t) m(t + s)
    shifts = np.arange(-max_shift, max_shift + 1)
    # Normalized by the overlap of each shift, so that a long shift is not favoured or penalized.
    counts = n - np.abs(shifts)
    r = xc[shifts % size] / counts / np.sqrt((c**2).sum() / n * (m**2).sum() / n)
    best = int(np.argmax(r))
    if r[best] < MIN_CORRELATION:
        return None, float(r[best])
    return float(shifts[best] * dt), float(r[best])


def _joint_limits(robot) -> dict[str, np.ndarray]:
    """(J,) arrays in ``robot.joint_names`` order: ``lo``/``hi`` position range (rad, +-inf where the
    model's joint is unlimited), ``velocity`` (rad/s) and ``effort`` (N·m) limits, nominal ``kp``
    (N·m/rad) and ``kd`` (N·m·s/rad) (inf where the config leaves them unset)."""
    import mujoco

    model = robot.load_spec().compile()
    lo, hi = np.full(len(robot.joint_names), -np.inf), np.full(len(robot.joint_names), np.inf)
    for j, name in enumerate(robot.joint_names):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid >= 0 and model.jnt_limited[jid]:
            lo[j], hi[j] = model.jnt_range[jid]
    per_joint = lambda values, what: (np.array(robot.per_joint(values, what)) if values
                                      else np.full(len(robot.joint_names), np.inf))
    return {"lo": lo, "hi": hi, "velocity": per_joint(robot.velocity_limit, "velocity_limit"),
            "effort": per_joint(robot.torque_limit, "torque_limit"),
            "kp": per_joint(robot.kp, "kp"), "kd": per_joint(robot.kd, "kd")}


def exclude_outliers(rec, robot, limits: dict[str, np.ndarray]) -> list[dict]:
    """Drop the messages of ``rec`` (which names exactly the robot's joints) that hold a gross
    outlier; the list of excluded values (see :func:`check_recordings`)."""
    order = [rec.joint_names.index(n) for n in robot.joint_names]
    excluded = []
    for topic, part in (("/joint_states", rec.joint_states), ("/joint_commands", rec.joint_commands)):
        found = []
        for field in _FIELDS[topic]:
            values = getattr(part, field)[:, order]
            # A measured speed or torque may spike for real (a gear closing its backlash, a foot
            # touching down): only the robot's limits judge it.
            statistical = topic == "/joint_commands" or field == "position"
            floor = _floor(field, limits) if statistical else None
            for i, j, reason in _outlier_flags(values, _limit_test(topic, field, limits), floor):
                found.append({"file": str(rec.path), "topic": topic, "index": int(i), "time": float(part.time[i]),
                              "field": field, "joint": robot.joint_names[j], "value": float(values[i, j]),
                              "reason": reason})
        found.sort(key=lambda e: e["index"])
        bad_rows = np.zeros(len(part.time), bool)
        bad_rows[[e["index"] for e in found]] = True
        n_bad = int(bad_rows.sum())
        if n_bad > MAX_OUTLIER_SHARE * len(bad_rows):
            e = found[0]
            raise _error(f"{rec.path}: topic {topic}: {n_bad} of {len(bad_rows)} messages hold gross outliers, e.g. "
                         f"message {e['index']}, field '{e['field']}', joint {e['joint']!r}: {e['value']:.6g} "
                         f"({e['reason']}); expected at most {MAX_OUTLIER_SHARE:.0%}: check the recording's units "
                         f"and that it is a recording of robot {robot.name!r}")
        if n_bad:
            for key, value in vars(part).items():
                if isinstance(value, np.ndarray) and len(value) == len(bad_rows):
                    setattr(part, key, value[~bad_rows])
        excluded += found
    return excluded


def _limit_test(topic: str, field: str, lim: dict[str, np.ndarray]):
    """(lo, hi) (J,) bounds from the model for this field, or None."""
    if field == "position":
        return lim["lo"] - LIMIT_MARGIN, lim["hi"] + LIMIT_MARGIN
    if topic == "/joint_states" and field in ("velocity", "effort"):
        bound = LIMIT_FACTOR * lim[field]
        return -bound, bound
    return None


def _floor(field: str, lim: dict[str, np.ndarray]) -> np.ndarray:
    """(J,) the smallest distance outside a column's bulk that counts as gross, from the model:
    ``LIMIT_MARGIN`` for positions, else ``FLOOR_SHARE`` of the robot's limit or nominal gain (of
    one SI unit where the robot config leaves it unset)."""
    if field == "position":
        return np.full_like(lim["lo"], LIMIT_MARGIN)
    scale = lim[field]
    return FLOOR_SHARE * np.where(np.isfinite(scale), scale, 1.0)


def _outlier_flags(x: np.ndarray, bounds, floor: np.ndarray | None) -> list[tuple[int, int, str]]:
    """(message, joint, reason) of each gross outlier in ``x`` (T, J): beyond ``bounds``, or an
    isolated value far outside the column's bulk. The bulk is the range between the column's
    ``OUTLIER_QUANTILE`` and ``1 - OUTLIER_QUANTILE`` quantiles (outliers rarer than that do not
    move it); far is more than ``RANGE_K`` such widths plus ``floor`` (J,) (the scale of a column
    that hardly moves, e.g. a fixed gain or a velocity command that is mostly zero) beyond it;
    isolated is that far from the median of its ``2 LOCAL_HALF_WINDOW + 1`` neighbours too (an
    excursion that lasts longer is motion, not a glitch). ``floor`` None: only ``bounds``."""
    from scipy.ndimage import median_filter

    out = []
    if bounds is not None:
        lo, hi = bounds
        for i, j in zip(*np.nonzero((x < lo) | (x > hi))):
            out.append((i, j, f"beyond the model's limits [{lo[j]:.4g}, {hi[j]:.4g}]"))
    if floor is None or len(x) < 2 * LOCAL_HALF_WINDOW + 1:
        return sorted(out)
    q_lo, q_hi = np.quantile(x, [OUTLIER_QUANTILE, 1 - OUTLIER_QUANTILE], axis=0)
    reach = RANGE_K * (q_hi - q_lo) + floor
    local = x - median_filter(x, size=(2 * LOCAL_HALF_WINDOW + 1, 1), mode="nearest")
    far = ((x < q_lo - reach) | (x > q_hi + reach)) & (np.abs(local) > reach)
    flagged = {(i, j) for i, j, _ in out}
    for i, j in zip(*np.nonzero(far)):
        if (i, j) not in flagged:
            out.append((i, j, f"isolated, and more than {reach[j]:.4g} outside the range [{q_lo[j]:.4g}, "
                               f"{q_hi[j]:.4g}] of the other values"))
    return sorted(out)
