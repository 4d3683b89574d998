"""Joint-command excitations for the synthetic recordings.

An ``Excitation`` is a list of ``Segment`` s played one after the other (and cycled, with fresh random
parameters each time, until the recording is full), the PD gains, the command rate and optional
feedforward torque.  ``build_commands`` turns it into the command stream a controller would send:
arrays sampled at ``command_rate_hz``; the driver holds each command until the next one acts.

Segments for ``fixed_base`` (legs hanging free on the stand), each joint with its own random draw
around the default pose (hip 0.0, thigh 0.9, calf -1.8 rad) and a base amplitude per joint kind
(``FIXED_BASE_AMPLITUDE``) times ``Segment.amplitude``:

- ``hold``: the default pose (steady state: encoder offset, gravity load);
- ``steps``: random levels in ±A held ``dwell_s`` each (torque sign changes, large errors, speed);
- ``ramp``: a slow triangle wave of ±A at ``f_min..f_max`` Hz (constant speed, velocity reversals:
  dry friction shows as a steady tracking error);
- ``chirp``: a linear sweep ``f_min -> f_max`` Hz, amplitude capped so the speed stays below
  ``max_speed`` rad/s (inertia, damping, latency);
- ``multisine``: 6 sines log-spaced in ``f_min..f_max`` with random phases, scaled to ±A and
  ``max_speed``;
- ``sine``: one sine of ±A at a random frequency in ``f_min..f_max`` with no speed cap (fast:
  torque-speed limits).

Gestures for ``floating_base`` (standing on the floor, never lifting more than two feet):

- ``hold``: stand;
- ``squat``: lower (or raise) the trunk by flexing thigh by ``a`` and calf by ``-2a`` on all legs,
  which keeps each foot under its hip;
- ``sway``: weight shifting: lateral (all abductions together), fore-aft (all thighs together),
  roll and pitch (left/right and front/rear squat differences), random frequencies 0.3–0.8 Hz;
- ``step``: in-place trot at 1.5–2 Hz: diagonal pairs (FR+RL, FL+RR) alternately flex the knee
  (half-sine, ~6 cm foot lift) so the feet have stance and swing;
- ``splay``: left and right feet pushed apart and together (opposite abductions) and front and rear
  feet apart (opposite thighs).  Stuck feet cannot follow, so the legs push sideways on the floor:
  with a low foot mu the feet slide, with the nominal 0.8 they mostly stick.

Every segment is tapered in and out with a raised cosine of ``taper_s`` so segment boundaries
are continuous (except inside ``steps``, which are steps on purpose).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from .model import DEFAULT_POSE, JOINT_NAMES, LEGS, joint_kind

#: Joint ranges of go1.xml, rad, per joint kind; commands are kept ``RANGE_MARGIN`` inside them.
JOINT_RANGE = {"hip": (-0.863, 0.863), "thigh": (-0.686, 4.501), "calf": (-2.818, -0.888)}
RANGE_MARGIN = 0.05  # rad

FIXED_BASE_KINDS = ("hold", "steps", "ramp", "chirp", "multisine", "sine")
FLOATING_BASE_KINDS = ("hold", "squat", "sway", "step", "splay")

#: Base excitation amplitude on the stand, rad, per joint kind (scaled by ``Segment.amplitude``).
FIXED_BASE_AMPLITUDE = {"hip": 0.3, "thigh": 0.5, "calf": 0.5}


@dataclass(frozen=True)
class Segment:
    """One piece of an excitation.

    ``kind``: see the module docstring; ``duration_s`` s; ``amplitude``: scale on the default
    amplitude; ``f_min``/``f_max`` Hz; ``dwell_s`` (min, max) s per level for ``steps``;
    ``max_speed`` rad/s cap for ``chirp`` and ``multisine``.
    """

    kind: str
    duration_s: float
    amplitude: float = 1.0
    f_min: float = 0.2
    f_max: float = 3.0
    dwell_s: tuple[float, float] = (0.4, 1.0)
    max_speed: float = 8.0


@dataclass(frozen=True)
class Excitation:
    """A command program.

    - ``segments``: played in order and cycled until the recording is full;
    - ``command_rate_hz``: how often the controller sends a command (50–500 Hz);
    - ``kp`` N·m/rad, ``kd`` N·m·s/rad: commanded gains, or ``gain_schedule`` = ((kp, kd), ...)
      cycled per segment when given (varying gains separates gain scale from strength);
    - ``velocity_feedforward``: send the reference's derivative as ``velocity`` (else 0);
    - ``tau_ff_amplitude`` N·m: peak of a random 0.1–2 Hz multisine feedforward torque per joint;
    - ``joints``: the excited joints (others hold the default pose); None: all.
    - ``taper_s`` s: raised-cosine fade at each segment's start and end.
    """

    segments: tuple[Segment, ...]
    command_rate_hz: float = 500.0
    kp: float = 30.0
    kd: float = 0.8
    gain_schedule: tuple[tuple[float, float], ...] = ()
    velocity_feedforward: bool = True
    tau_ff_amplitude: float = 0.0
    joints: tuple[str, ...] | None = None
    taper_s: float = 0.25

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class Commands:
    """The command stream, K commands of J joints: what ``/joint_commands`` records.

    ``time`` (K,) s from the start of the recording (strictly increasing); ``position`` (K, J) rad,
    ``velocity`` (K, J) rad/s, ``effort`` (K, J) N·m feedforward, ``kp`` (K, J) N·m/rad,
    ``kd`` (K, J) N·m·s/rad.
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    segment_starts: list[tuple[float, str]] = field(default_factory=list)


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------


def _taper(tau: np.ndarray, duration: float, width: float):
    """Raised-cosine window (K,) and its derivative (K,) 1/s over [0, duration]."""
    w = np.ones_like(tau)
    dw = np.zeros_like(tau)
    width = min(width, duration / 2.0)
    if width <= 0:
        return w, dw
    a = tau < width
    w[a] = 0.5 * (1 - np.cos(np.pi * tau[a] / width))
    dw[a] = 0.5 * np.pi / width * np.sin(np.pi * tau[a] / width)
    b = tau > duration - width
    u = (duration - tau[b]) / width
    w[b] = 0.5 * (1 - np.cos(np.pi * u))
    dw[b] = -0.5 * np.pi / width * np.sin(np.pi * u)
    return w, dw


def _steps(tau, duration, amp, dwell, rng):
    """Piecewise-constant random levels in ±amp, each held a random dwell in ``dwell`` s."""
    edges = [0.0]
    while edges[-1] < duration:
        edges.append(edges[-1] + rng.uniform(*dwell))
    levels = rng.uniform(-amp, amp, size=len(edges))
    idx = np.searchsorted(np.asarray(edges), tau, side="right") - 1
    return levels[idx], np.zeros_like(tau)


def _triangle(tau, amp, freq, phase):
    """Triangle wave ±amp (rad) of ``freq`` Hz and its derivative, phase in cycles."""
    x = (tau * freq + phase) % 1.0
    o = amp * np.where(x < 0.5, 4 * x - 1, 3 - 4 * x)
    od = amp * 4 * freq * np.where(x < 0.5, 1.0, -1.0)
    return o, od


def _chirp(tau, duration, amp, f0, f1, vmax, phase):
    """Linear chirp f0 -> f1 Hz, amplitude min(amp, vmax / (2π f)); value and derivative."""
    k = (f1 - f0) / duration
    f = f0 + k * tau
    ph = 2 * np.pi * (f0 * tau + 0.5 * k * tau**2) + phase
    cap = vmax / (2 * np.pi * f)
    a = np.minimum(amp, cap)
    da = np.where(cap < amp, -vmax / (2 * np.pi * f**2) * k, 0.0)
    return a * np.sin(ph), a * np.cos(ph) * 2 * np.pi * f + da * np.sin(ph)


def _multisine(tau, amp, f0, f1, vmax, rng, n=6):
    """Sum of ``n`` log-spaced sines in f0..f1 Hz, random phases, scaled to ±amp and ≤ vmax."""
    freqs = np.geomspace(f0, f1, n) * rng.uniform(0.9, 1.1, size=n)
    phases = rng.uniform(0, 2 * np.pi, size=n)
    weights = 1.0 / np.sqrt(freqs)  # tilt towards low frequencies so positions stay large
    arg = 2 * np.pi * np.outer(tau, freqs) + phases
    o = np.sin(arg) @ weights
    od = (np.cos(arg) * (2 * np.pi * freqs)) @ weights
    scale = amp / max(np.abs(o).max(), 1e-9)
    scale = min(scale, vmax / max(np.abs(od).max(), 1e-9))
    return o * scale, od * scale


def _leg_joint(leg: str, part: str) -> int:
    return JOINT_NAMES.index(f"{leg}_{part}_joint")


def _fixed_segment(seg: Segment, tau, exc: Excitation, rng):
    """Offsets (K, J) rad and their derivatives (K, J) rad/s for one stand segment."""
    K, J = len(tau), len(JOINT_NAMES)
    o = np.zeros((K, J))
    od = np.zeros((K, J))
    excited = exc.joints if exc.joints is not None else JOINT_NAMES
    for j, name in enumerate(JOINT_NAMES):
        # Draw for every joint (excited or not) so that the random stream, and so each joint's
        # signal, does not depend on which joints are excited.
        amp = FIXED_BASE_AMPLITUDE[joint_kind(name)] * seg.amplitude
        r = np.random.default_rng(rng.integers(2**63))
        if seg.kind == "hold":
            oj, odj = np.zeros(K), np.zeros(K)
        elif seg.kind == "steps":
            oj, odj = _steps(tau, seg.duration_s, amp, seg.dwell_s, r)
        elif seg.kind == "ramp":
            oj, odj = _triangle(tau, amp, r.uniform(seg.f_min, seg.f_max), r.uniform(0, 1))
        elif seg.kind == "chirp":
            oj, odj = _chirp(
                tau, seg.duration_s, amp, seg.f_min, seg.f_max, seg.max_speed, r.uniform(0, 2 * np.pi)
            )
        elif seg.kind == "multisine":
            oj, odj = _multisine(tau, amp, seg.f_min, seg.f_max, seg.max_speed, r)
        elif seg.kind == "sine":
            f = r.uniform(seg.f_min, seg.f_max)
            ph = r.uniform(0, 2 * np.pi)
            oj = amp * np.sin(2 * np.pi * f * tau + ph)
            odj = amp * 2 * np.pi * f * np.cos(2 * np.pi * f * tau + ph)
        else:
            raise ValueError(f"unknown fixed_base segment kind {seg.kind!r}; known: {FIXED_BASE_KINDS}")
        if name in excited:
            o[:, j], od[:, j] = oj, odj
    return o, od


def _floating_segment(seg: Segment, tau, rng):
    """Offsets (K, J) rad and derivatives (K, J) rad/s for one floor gesture."""
    K, J = len(tau), len(JOINT_NAMES)
    o = np.zeros((K, J))
    od = np.zeros((K, J))
    A = seg.amplitude

    def add(leg, part, val, dval):
        j = _leg_joint(leg, part)
        o[:, j] += val
        od[:, j] += dval

    def shorten(leg, a, da):
        # thigh +a, calf -2a keeps the foot under the hip and shortens the leg (see module doc).
        add(leg, "thigh", a, da)
        add(leg, "calf", -2 * a, -2 * da)

    def sine(amp, f_lo, f_hi):
        f = rng.uniform(f_lo, f_hi)
        ph = rng.uniform(0, 2 * np.pi)
        return amp * np.sin(2 * np.pi * f * tau + ph), amp * 2 * np.pi * f * np.cos(2 * np.pi * f * tau + ph)

    if seg.kind == "hold":
        pass
    elif seg.kind == "squat":
        # depth a in [-0.12, 0.1] rad (negative: stand taller), one or two cycles per segment
        depth = A * rng.uniform(-0.12, 0.1)
        f = rng.integers(1, 3) / seg.duration_s
        s = 0.5 * (1 - np.cos(2 * np.pi * f * tau))
        ds = 0.5 * 2 * np.pi * f * np.sin(2 * np.pi * f * tau)
        for leg in LEGS:
            shorten(leg, depth * s, depth * ds)
    elif seg.kind == "sway":
        lat, dlat = sine(0.1 * A, 0.3, 0.8)
        fa, dfa = sine(0.1 * A, 0.3, 0.8)
        roll, droll = sine(0.03 * A, 0.3, 0.8)
        pitch, dpitch = sine(0.03 * A, 0.3, 0.8)
        for leg in LEGS:
            add(leg, "hip", lat, dlat)
            add(leg, "thigh", fa, dfa)
            side = 1.0 if leg[1] == "L" else -1.0
            end = 1.0 if leg[0] == "F" else -1.0
            shorten(leg, side * roll + end * pitch, side * droll + end * dpitch)
    elif seg.kind == "step":
        f = rng.uniform(1.5, 2.0)  # gait frequency, Hz
        lift = 0.2 * A  # leg shortening at mid-swing, rad of thigh (~7 cm of foot lift)
        ph = 2 * np.pi * f * tau
        s, c = np.sin(ph), np.cos(ph) * 2 * np.pi * f
        for legs, sign in ((("FR", "RL"), 1.0), (("FL", "RR"), -1.0)):
            up = sign * s > 0
            a = np.where(up, lift * sign * s, 0.0)
            da = np.where(up, lift * sign * c, 0.0)
            for leg in legs:
                # Knee flex (calf -2a) with the thigh swung slightly forward (-0.2a) rather than
                # the foot-under-hip +a: open-loop stepping then drifts ~1.5 cm/s instead of ~10.
                add(leg, "thigh", -0.2 * a, -0.2 * da)
                add(leg, "calf", -2 * a, -2 * da)
    elif seg.kind == "splay":
        lat, dlat = sine(0.15 * A, 0.3, 0.6)
        fa, dfa = sine(0.15 * A, 0.3, 0.6)
        for leg in LEGS:
            side = 1.0 if leg[1] == "L" else -1.0  # positive abduction moves a foot to +y (left)
            end = 1.0 if leg[0] == "F" else -1.0  # positive thigh moves a foot backwards (-x)
            add(leg, "hip", side * lat, side * dlat)
            add(leg, "thigh", -end * fa, -end * dfa)
    else:
        raise ValueError(f"unknown floating_base gesture {seg.kind!r}; known: {FLOATING_BASE_KINDS}")
    return o, od


def _feedforward(t, amp, rng, n=4):
    """Random multisine feedforward torque (K,) N·m of peak <= amp, 0.1–2 Hz (bound analytic, so a
    shorter recording is a prefix of a longer one)."""
    freqs = np.geomspace(0.1, 2.0, n) * rng.uniform(0.9, 1.1, size=n)
    phases = rng.uniform(0, 2 * np.pi, size=n)
    weights = rng.uniform(0.5, 1.0, size=n)
    return amp * (np.sin(2 * np.pi * np.outer(t, freqs) + phases) @ weights) / weights.sum()


def build_commands(exc: Excitation, setup: str, duration_s: float, rng: np.random.Generator) -> Commands:
    """Sample the excitation at ``command_rate_hz`` over [0, duration_s).

    ``rng`` draws every random choice (levels, frequencies, phases), so a seed gives the same
    stream; a shorter recording with the same seed is a prefix of a longer one.
    """
    if not exc.segments:
        raise ValueError("excitation needs at least one segment")
    if not 1.0 <= exc.command_rate_hz <= 1000.0:
        raise ValueError(f"command_rate_hz must be in [1, 1000], got {exc.command_rate_hz}")
    if setup not in ("fixed_base", "floating_base"):
        raise ValueError(f"unknown setup {setup!r}")
    ff_rng = np.random.default_rng(rng.integers(2**63))  # drawn first: independent of segment count
    # Lay out whole segments until the recording is covered; evaluate each on its full grid (so
    # per-segment normalisations do not depend on where the recording ends), then truncate.
    plan, t0, i = [], 0.0, 0
    while t0 < duration_s:
        seg = exc.segments[i % len(exc.segments)]
        plan.append(
            (
                t0,
                seg,
                exc.gain_schedule[i % len(exc.gain_schedule)] if exc.gain_schedule else (exc.kp, exc.kd),
            )
        )
        t0 += seg.duration_s
        i += 1
    n = int(np.ceil(duration_s * exc.command_rate_hz - 1e-9))
    n_full = int(np.ceil(t0 * exc.command_rate_hz - 1e-9))
    t = np.arange(n_full) / exc.command_rate_hz
    J = len(JOINT_NAMES)
    o = np.zeros((n_full, J))
    od = np.zeros((n_full, J))
    kp = np.zeros((n_full, J))
    kd = np.zeros((n_full, J))
    for t0, seg, gains in plan:
        sel = (t >= t0) & (t < t0 + seg.duration_s)
        tau = t[sel] - t0
        if setup == "fixed_base":
            so, sod = _fixed_segment(seg, tau, exc, rng)
        else:
            so, sod = _floating_segment(seg, tau, rng)
        w, dw = _taper(tau, seg.duration_s, exc.taper_s)
        o[sel] = so * w[:, None]
        od[sel] = sod * w[:, None] + so * dw[:, None]
        kp[sel], kd[sel] = gains
    t, o, od, kp, kd = t[:n], o[:n], od[:n], kp[:n], kd[:n]
    starts = [(t0, seg.kind) for t0, seg, _ in plan]

    tau_ff = np.zeros((n, J))
    if exc.tau_ff_amplitude > 0:
        for j in range(J):
            tau_ff[:, j] = _feedforward(t, exc.tau_ff_amplitude, ff_rng)
    # Like a real controller, never command past the joint range; where clipped, the target is
    # constant, so its velocity is 0.
    lo = np.array([JOINT_RANGE[joint_kind(nm)][0] for nm in JOINT_NAMES]) + RANGE_MARGIN
    hi = np.array([JOINT_RANGE[joint_kind(nm)][1] for nm in JOINT_NAMES]) - RANGE_MARGIN
    q = DEFAULT_POSE[None, :] + o
    clipped = (q < lo) | (q > hi)
    q = np.clip(q, lo, hi)
    od[clipped] = 0.0
    return Commands(
        time=t,
        position=q,
        velocity=od if exc.velocity_feedforward else np.zeros_like(od),
        effort=tau_ff,
        kp=kp,
        kd=kd,
        segment_starts=starts,
    )
