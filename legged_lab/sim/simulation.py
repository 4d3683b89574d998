"""MuJoCo Warp model and data for many worlds, with torch views and graph capture.

Every array here is a view: writing ``sim.ctrl[:] = tau`` writes the Warp buffer the next physics
step reads, and ``sim.qpos`` shows the state the last step wrote, without copies. Per-world
physics fields (friction, masses, COM, armature, damping, frictionloss) are allocated batched
when named in ``batched_fields``, and become (num_worlds, ...) views in ``sim.model_fields``.
"""

from __future__ import annotations

import contextlib

import mujoco
import mujoco_warp as mjw
import torch
import warp as wp

SOLVER_LIMIT_BITS = int(mjw.OverflowType.ITERATIONS | mjw.OverflowType.LS_ITERATIONS)
"""Flag bits of a solver that ran out of iterations (the step is still complete)."""
BUFFER_OVERFLOW_BITS = int(mjw.OverflowType.ALL) & ~SOLVER_LIMIT_BITS
"""Flag bits of a buffer (contacts, constraint rows, broadphase, ...) that overflowed: data was dropped."""

# Module-load timing lines would drown the training log.
wp.config.log_level = wp.LOG_WARNING

RANDOMIZABLE_FIELDS = (
    "geom_friction", "body_mass", "body_ipos", "body_inertia", "dof_armature", "dof_damping", "dof_frictionloss",
)
# Fields whose change invalidates quantities MuJoCo Warp derives at put_model time.
_NEEDS_SET_CONST = {"body_mass", "body_ipos", "body_inertia", "dof_armature"}


def resolve_device(device: str | None) -> str:
    """"cuda" when there is a GPU, else "cpu"; an explicit "cuda" without a GPU is an error."""
    if device in (None, "", "auto"):
        return "cuda:0" if torch.cuda.is_available() else "cpu"
    if device not in ("cpu", "cuda") and not (device.startswith("cuda:") and device[5:].isdigit()):
        raise ValueError(f"device: expected 'cpu', 'cuda' or 'cuda:N', got {device!r}")
    if device == "cpu":
        return device
    if not torch.cuda.is_available():
        raise ValueError(f"device: {device!r} requested but no CUDA GPU is available; use device=cpu")
    if device == "cuda":
        return "cuda:0"
    if int(device[5:]) >= torch.cuda.device_count():
        raise ValueError(f"device: {device!r} requested but this machine has {torch.cuda.device_count()} CUDA GPU(s), "
                         f"cuda:0 to cuda:{torch.cuda.device_count() - 1}")
    return device


class Simulation:
    """``num_worlds`` copies of one MjModel stepped together on ``device``."""

    def __init__(self, model: mujoco.MjModel, num_worlds: int, device: str = "cpu", nconmax: int = 32,
                 njmax: int = 128, batched_fields: tuple[str, ...] = (), warn_solver_limit: bool = True):
        """``warn_solver_limit=False``: MuJoCo Warp does not print a line for each world-step whose
        solver stopped at its iteration limit (``solver_limited`` still reports them). For a limit
        set on purpose: under a cap of 10 a 256-world CPU rollout printed thousands of such lines,
        and on a GPU each is a printf inside the solver's kernels. The mask is compiled into the
        kernels, so the default keeps the kernels (and a prebuilt kernel cache) of MuJoCo Warp's own."""
        self.mj_model = model
        self.num_worlds = num_worlds
        self.device = torch.device(resolve_device(device))
        self.wp_device = wp.get_device(str(self.device))
        unknown = set(batched_fields) - set(RANDOMIZABLE_FIELDS)
        if unknown:
            raise ValueError(f"batched_fields: unknown {sorted(unknown)}; valid: {list(RANDOMIZABLE_FIELDS)}")
        with wp.ScopedDevice(self.wp_device):
            self.model = mjw.put_model(model, batch_sizes={f: num_worlds for f in batched_fields})
            if not warn_solver_limit:
                self.model.opt.warn_overflow = int(self.model.opt.warn_overflow) & ~SOLVER_LIMIT_BITS
            self.data = mjw.make_data(model, nworld=num_worlds, nconmax=nconmax, njmax=njmax)
        self.nconmax, self.njmax = nconmax, njmax
        self.wp_stream = None
        if self.device.type == "cuda":
            # torch and Warp share Warp's (non-default) stream: their kernels stay ordered without
            # events, and a graph can be captured on it (not on the legacy default stream).
            self.wp_stream = wp.get_stream(self.wp_device)
            torch.cuda.set_stream(wp.stream_to_torch(self.wp_stream))
        self._step_graph = None
        self._launch_graph = True

        t = wp.to_torch
        d = self.data
        self.qpos, self.qvel, self.ctrl, self.qacc = t(d.qpos), t(d.qvel), t(d.ctrl), t(d.qacc)
        self.qfrc_applied, self.xfrc_applied = t(d.qfrc_applied), t(d.xfrc_applied)
        self.xpos, self.xquat, self.xipos = t(d.xpos), t(d.xquat), t(d.xipos)
        self.site_xpos = t(d.site_xpos)
        self.cvel = t(d.cvel)
        self.sensordata = t(d.sensordata)
        self.time = t(d.time)
        self.nacon = t(d.nacon)
        self.contact_geom = t(d.contact.geom)
        self.contact_dist = t(d.contact.dist)
        self.contact_worldid = t(d.contact.worldid)
        self.overflow = t(d.overflow)
        self.nefc = t(d.nefc)
        self.model_fields: dict[str, torch.Tensor] = {f: t(getattr(self.model, f)) for f in batched_fields}
        self._needs_set_const = False
        self.geom_bodyid = torch.as_tensor(model.geom_bodyid, device=self.device, dtype=torch.long)
        self._contact_slot = torch.arange(self.contact_dist.shape[0], device=self.device)

    # -- stepping ---------------------------------------------------------------------------
    @contextlib.contextmanager
    def _scope(self):
        with wp.ScopedDevice(self.wp_device):
            if self.wp_stream is not None:
                with wp.ScopedStream(self.wp_stream):
                    yield
            else:
                yield

    def physics_step(self) -> None:
        """One physics step of every world (a Warp graph launch once ``capture_physics`` ran)."""
        if self._step_graph is not None and self._launch_graph:
            wp.capture_launch(self._step_graph)
        else:
            with self._scope():
                mjw.step(self.model, self.data)

    @contextlib.contextmanager
    def stepping_kernels(self):
        """``physics_step`` issues ``mjw.step``'s kernels instead of launching its graph: inside a
        capture of a larger graph, where a graph launch cannot be recorded."""
        self._launch_graph = False
        try:
            yield
        finally:
            self._launch_graph = True

    def capture_physics(self) -> None:
        """Record ``mjw.step`` as a Warp graph (CUDA or CPU), so each step is one launch."""
        with self._scope():
            mjw.step(self.model, self.data)  # compiles kernels outside the capture
            with wp.ScopedCapture() as capture:
                mjw.step(self.model, self.data)
        self._step_graph = capture.graph

    def forward(self) -> None:
        """Recompute positions, velocities and contacts from qpos/qvel (after a reset)."""
        with self._scope():
            mjw.forward(self.model, self.data)

    # -- per-world fields ---------------------------------------------------------------------
    def field(self, name: str) -> torch.Tensor:
        """(num_worlds, n, ...) view of a batched model field; write it, then call ``commit_fields``."""
        if name not in self.model_fields:
            raise KeyError(f"model field {name!r} is not batched; batched: {sorted(self.model_fields)}")
        if name in _NEEDS_SET_CONST:
            self._needs_set_const = True
        return self.model_fields[name]

    def commit_fields(self) -> None:
        """Recompute the derived quantities (subtree masses, invweights, ...) after field changes."""
        if self._needs_set_const:
            with self._scope():
                mjw.set_const(self.model, self.data)
            self._needs_set_const = False

    # -- contacts and health ------------------------------------------------------------------
    def body_ground_contact(self, ground_geom: int, threshold: float = 0.0) -> torch.Tensor:
        """(num_worlds, nbody) bool: body touches the ground geom (penetration below ``threshold``, m).

        Contacts live in one array shared by all worlds; entries past ``nacon`` are stale, so they
        are masked on the device instead of slicing by a host-side count. The flags are scattered
        without atomics: every contact that does not count writes to a slot of its own past the
        (world, body) table, where an atomic add of zeros would have queued most of the array on
        the same few addresses.
        """
        n = self.contact_dist.shape[0]
        cells = self.num_worlds * self.mj_model.nbody
        geom = self.contact_geom
        on_ground = (geom[:, 0] == ground_geom) | (geom[:, 1] == ground_geom)
        other = torch.where(geom[:, 0] == ground_geom, geom[:, 1], geom[:, 0]).clamp_min(0)
        active = (self._contact_slot < self.nacon) & on_ground & (self.contact_dist < threshold)
        flat = self.contact_worldid.clamp(0, self.num_worlds - 1) * self.mj_model.nbody + self.geom_bodyid[other]
        flat = torch.where(active, flat, cells + self._contact_slot)
        touch = torch.zeros(cells + n, dtype=torch.bool, device=self.device)
        # Duplicates of one (world, body) all write True: no race on the result. A scalar fill, not
        # ``touch[flat] = True``, which would copy a host tensor (and break CUDA graph capture).
        touch.index_fill_(0, flat, True)
        return touch[:cells].view(self.num_worlds, self.mj_model.nbody)

    def overflowed(self) -> torch.Tensor:
        """(num_worlds,) bool: contact or constraint buffers overflowed since the flags were last cleared.

        MuJoCo Warp's per-world flags also mark a solver that stopped at its iteration limit; those
        bits are ``solver_limited``, not an overflow (nothing is dropped)."""
        return (self.overflow & BUFFER_OVERFLOW_BITS) != 0

    def solver_limited(self) -> torch.Tensor:
        """(num_worlds,) bool: the constraint solver or its line search stopped at its iteration limit
        since the flags were last cleared."""
        return (self.overflow & SOLVER_LIMIT_BITS) != 0

    def clear_overflow(self) -> None:
        """Zero the per-world flags. MuJoCo Warp only ORs into them (and ``reset_data`` clears a reset
        world's), so without this one event would mark every later step of the episode."""
        self.overflow.zero_()
