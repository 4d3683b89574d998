"""Per-world task state of latent-style locomotion: velocity command, style code, motion window, planner timer.

``LatentStyleCommand`` is the env's ``command_class``. ``command`` (num_envs, 3) is the task (vx, vy m/s,
yaw rate rad/s), resampled as in velocity tracking. ``style`` (num_envs, n_codes, n_classes) is the
commanded style code (one-hot per categorical slot), set from one of two sources per world:

- ``planner``: every ``planning_interval_s`` the style model's best-of-K planner proposes the code of
  the coming motion window from the world's current state (and its velocity command); the reward
  then takes the library of the gait that code decodes to (``planned_gait``) as the cluster;
- ``library``: a code drawn from one gait's code library (the encoder's codes of that gait's data
  windows), held for a time drawn from ``library_hold_s``. This is how ``play`` forces a style.

Each world keeps a rolling window (num_envs, T, D) of its own raw motion features on the device; the
style reward encodes it with the style model's encoder and compares with ``style``. ``valid`` counts
the steps of the current episode in the window, so a window that still holds the previous episode
earns no style reward.

Forcing (``forced_style``): "" = training mix (each episode is a planner world with probability
``planner_fraction``, otherwise a library world of a gait drawn by ``gait_weights``); "planner"; a gait name
("trot"); a schedule "trot@0;bound@5" (gait or "planner" from that episode time in s on, ";" or
"," separated) for a style switch during the rollout; or "split": world b holds gait b mod n_gaits
(library codes) for whole episodes, for evaluating every gait in one batch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch

from legged_lab.config import ConfigError
from legged_lab.envs.cfg import VelocityCommandCfg
from legged_lab.mdp.commands import VelocityCommand
from legged_lab.mdp.motion_prior import MotionPrior, MotionPriorCfg
from tools.latent import DataError, StyleModel, load_episodes

if TYPE_CHECKING:
    from legged_lab.envs.env import LeggedEnv

PLANNER = -1  # source id of planner worlds in ``gait``

DATA = Path(__file__).resolve().parent / "data"  # what made each file: data/provenance.json
DEFAULT_STYLE_FILE = str(DATA / "style_go1.pt")
DEFAULT_START_DATA = str(DATA / "train")


@dataclass
class LatentStyleCommandCfg(VelocityCommandCfg):
    style_file: str = DEFAULT_STYLE_FILE
    """Style model file written by ``tools.latent.export_style`` (model, normalization, libraries)."""
    planning_interval_s: float = 0.48
    """Time between planner calls of a planner world, s (one motion window of the style model)."""
    planner_k: int = 8
    """Samples of the best-of-K planner."""
    planner_temperature: float = 1.0
    """Prior logits / temperature while planning (>1 samples more diverse styles)."""
    planner_fraction: float = 0.25
    """Share of training episodes whose style comes from the planner; the rest draw library codes."""
    planner_batch: float = 0.1
    """Most worlds the planner serves in one step, as a share of all worlds (1.0: every world that is
    due). The worlds due beyond it wait for a later step, the most overdue first. Planning every
    world costs about 7.5 (H100) to 12 (one CPU thread) encoder passes over every window (K decodes
    per world), while in the training mix about 1 % of the worlds are due per step (a quarter of them
    are planner worlds, each due once per ``planning_interval_s``)."""
    library_hold_s: tuple[float, float] = (2.0, 4.0)
    """How long a library code is held before the next one is drawn from the same gait, s."""
    gait_weights: dict[str, float] = field(default_factory=dict)
    """Relative share of the library episodes that each gait gets in the training mix, by gait name
    (``{pace: 2}``: pace twice as often as each other gait); a gait not named weighs 1, {} = uniform.
    Planner worlds and their start states are not affected."""
    motion_weights: dict[str, float] = field(default_factory=dict)
    """Factor on each feature group of the style model (``joint_pos``, ``foot_contact``, ...) in the motion
    distance (``style_motion_distance``) that the style reward's motion factor and the evaluation take; a
    group not named keeps 1, {} = every group alike. ``{foot_contact: 3}`` counts a window's contact
    pattern three times, for a policy whose joints move like the gait while its feet do not."""
    forced_style: str = ""
    """"" (training mix), "planner", a gait name, or a schedule "GAIT@T_S;GAIT@T_S" (see module doc)."""
    start_from_data: float = 0.0
    """Share of episodes that start in a frame of ``start_data`` of the world's gait (planner worlds: a
    random gait), through the ``reset_to_style_data`` event; 0 = every episode from the usual reset."""
    start_with_history: bool = False
    """Episodes started in data also take the frame's T-1 predecessors into the style window, so the style
    reward scores them from the first step (otherwise it is zero for the first T-1 steps, and a policy
    that leaves the gait it started in meets no cost for it then). Needs ``start_from_data`` > 0."""
    start_data: str = DEFAULT_START_DATA
    """Motion data (file or folder, ``gait``-labelled) whose frames serve as start states."""
    motion_prior: MotionPriorCfg = field(default_factory=MotionPriorCfg)
    """Adversarial motion prior on the style model's features (``motion_prior.enabled``; its reward is
    the ``motion_prior`` term): a discriminator, trained beside the policy, that pays motion like ``prior_data``."""
    prior_data: str = DEFAULT_START_DATA
    """Motion data (file or folder) whose snippets the motion prior takes as real; every gait in it counts alike."""


def parse_schedule(spec: str, gait_names: list[str]) -> list[tuple[float, int]]:
    """``forced_style`` -> [(start time s, gait index or PLANNER)], sorted, starting at 0."""
    out = []
    for part in spec.replace(",", ";").split(";"):
        part = part.strip()
        if not part:
            continue
        name, _, at = part.partition("@")
        name = name.strip()
        try:
            t = float(at) if at else 0.0
        except ValueError:
            raise ConfigError(f"env.commands.forced_style: bad time in {part!r}; expected GAIT@SECONDS") from None
        if name == "planner":
            idx = PLANNER
        elif name in gait_names:
            idx = gait_names.index(name)
        else:
            raise ConfigError(f"env.commands.forced_style: unknown style {name!r}; expected 'planner' or one of "
                             f"{gait_names} (optionally @SECONDS, ';'-separated)")
        out.append((t, idx))
    out.sort()
    if not out or out[0][0] > 0.0:
        raise ConfigError(f"env.commands.forced_style: {spec!r} must say the style from time 0 on")
    return out


class LatentStyleCommand:
    def __init__(self, env: LeggedEnv, cfg: LatentStyleCommandCfg):
        self.env, self.cfg = env, cfg
        dev, n = env.device, env.num_envs
        self.velocity = VelocityCommand(env, cfg)
        self.command = self.velocity.command
        """(num_envs, 3): vx m/s, vy m/s, yaw rate rad/s."""
        try:
            self.model = StyleModel.load(cfg.style_file, dev)
        except (OSError, ValueError) as e:
            raise ConfigError(f"env.commands.style_file: {e}") from None
        m = self.model
        self.T, self.D = m.T, m.D
        # Draws use torch's default generator (seeded by the env): the env step may be replayed as a
        # CUDA graph, which advances only the default generator's state between replays.
        self.style = torch.zeros(n, m.n_codes, m.n_classes, device=dev)
        """(num_envs, n_codes, n_classes) commanded style code, one-hot per slot."""
        self.window = torch.zeros(n, self.T, self.D, device=dev)
        """(num_envs, T, D) raw motion features of the last T policy steps, oldest first."""
        self.valid = torch.zeros(n, dtype=torch.long, device=dev)
        self.gait = torch.zeros(n, dtype=torch.long, device=dev)
        """(num_envs,) gait whose library the code comes from, or PLANNER."""
        self.planned_gait = torch.zeros(n, dtype=torch.long, device=dev)
        """(num_envs,) a planner world's gait as its planned code decodes it (``StyleModel.gait_of``)."""
        self.next_draw = torch.zeros(n, device=dev)
        """(num_envs,) time until the next planner call or library draw, s."""
        self.split = cfg.forced_style == "split"
        self.schedule = parse_schedule(cfg.forced_style, m.gait_names) if cfg.forced_style and not self.split else None
        if self.schedule is not None:
            self._uses_planner = any(g == PLANNER for _, g in self.schedule)
        else:
            self._uses_planner = cfg.planner_fraction > 0 and not self.split
        hold_lo, hold_hi = cfg.library_hold_s
        if not 0 < hold_lo <= hold_hi:
            raise ConfigError(f"env.commands.library_hold_s: expected [low, high] with 0 < low <= high (s), "
                              f"got {list(cfg.library_hold_s)}")
        if not 0.0 <= cfg.planner_fraction <= 1.0:
            raise ConfigError(f"env.commands.planner_fraction: expected a value in [0, 1], got {cfg.planner_fraction}")
        if not (isinstance(cfg.planner_k, int) and cfg.planner_k >= 1):
            raise ConfigError(f"env.commands.planner_k: expected a positive integer (candidates per plan), "
                              f"got {cfg.planner_k!r}")
        if not cfg.planner_temperature > 0:
            raise ConfigError(f"env.commands.planner_temperature: expected a positive number, "
                              f"got {cfg.planner_temperature!r}")
        if not 0.0 < cfg.planner_batch <= 1.0:
            raise ConfigError(f"env.commands.planner_batch: expected a share of the worlds in (0, 1], "
                              f"got {cfg.planner_batch}")
        self.gait_cdf = self._gait_cdf(cfg.gait_weights, m.gait_names, dev)
        """(n_gaits,) cumulative share of each gait among library episodes, or None for uniform."""
        try:
            self.motion_feature_weight = m.group_weight(dict(cfg.motion_weights)) if cfg.motion_weights else None
            """(D,) column weights of ``style_motion_distance``, or None for the style model's own."""
        except ValueError as e:
            raise ConfigError(f"env.commands.motion_weights: {e}") from None
        self.planner_batch = min(n, math.ceil(cfg.planner_batch * n))
        """Worlds the planner serves per step."""
        if cfg.planning_interval_s <= 0:
            raise ConfigError(f"env.commands.planning_interval_s: expected > 0 s, got {cfg.planning_interval_s}")
        if not 0.0 <= cfg.start_from_data <= 1.0:
            raise ConfigError(f"env.commands.start_from_data: expected a share in [0, 1], got {cfg.start_from_data}")
        self.start_frames = None
        if cfg.start_from_data > 0:
            from tasks.latent_style.start_states import StartFrames

            history = (m.feature_names, m.T) if cfg.start_with_history else None
            self.start_frames = StartFrames(cfg.start_data, m.gait_names, env.num_joints, dev, history=history)
        elif cfg.start_with_history:
            raise ConfigError("env.commands.start_with_history: needs env.commands.start_from_data > 0 "
                              "(only episodes started in data have a history)")
        self.keeps_history = self.start_frames is not None and self.start_frames.history_window is not None
        """Whether episodes started in data begin with the frame's history in the style window."""
        self.starts_in_data = torch.zeros(n, dtype=torch.bool, device=dev)
        """(num_envs,) whether the world's current episode started in a data frame."""
        self.start_gait = torch.zeros(n, dtype=torch.long, device=dev)
        self.start_frame = torch.zeros(n, dtype=torch.long, device=dev)
        self.motion_prior = None
        if cfg.motion_prior.enabled:
            self.motion_prior = self._build_motion_prior(cfg, env)
            env.learners["motion_prior"] = self.motion_prior
        self.schedule_t = None if self.schedule is None else torch.tensor([t for t, _ in self.schedule], device=dev)
        self.schedule_g = None if self.schedule is None else torch.tensor([g for _, g in self.schedule], device=dev)
        # Every world holds a library code from the start (never an all-zero code): its gait's, or for a
        # planner world, which may wait a few steps for its first plan (planner_batch), a random gait's.
        self.resample(torch.ones(n, dtype=torch.bool, device=dev))
        self._draw_library(torch.ones(n, dtype=torch.bool, device=dev))
        if self._uses_planner:
            waiting = (self.gait == PLANNER)[:, None, None]
            gait = torch.randint(len(m.gait_names), (n,), device=dev)
            self.style.copy_(torch.where(waiting, m.sample_library(gait), self.style))
            self.planned_gait.copy_(gait)

    @staticmethod
    def _gait_cdf(weights: dict[str, float], gait_names: list[str], dev) -> torch.Tensor | None:
        if not weights:
            return None  # randint, so the default keeps the random stream of earlier runs
        unknown = sorted(set(weights) - set(gait_names))
        if unknown:
            raise ConfigError(f"env.commands.gait_weights: unknown gait(s) {unknown}; the style model's gaits "
                              f"are {gait_names}")
        w = [weights.get(g, 1.0) for g in gait_names]
        if not all(isinstance(v, (int, float)) and math.isfinite(v) and v >= 0 for v in w) or sum(w) <= 0:
            raise ConfigError(f"env.commands.gait_weights: expected finite weights >= 0, not all 0, got {weights}")
        return torch.tensor(np.cumsum(w) / sum(w), dtype=torch.float32, device=dev)

    def _draw_gait(self, n: int) -> torch.Tensor:
        """(n,) library gait per world, uniform or by ``gait_weights`` (inverse CDF: no host sync)."""
        dev = self.env.device
        if self.gait_cdf is None:
            return torch.randint(len(self.model.gait_names), (n,), device=dev)
        u = torch.rand(n, device=dev)
        return (u[:, None] >= self.gait_cdf[None, :-1]).sum(-1)

    def _build_motion_prior(self, cfg: LatentStyleCommandCfg, env: LeggedEnv) -> MotionPrior:
        frames = cfg.motion_prior.frames
        if not Path(cfg.prior_data).exists():
            raise ConfigError(f"env.commands.prior_data: {cfg.prior_data!r} not found (motion data files with the "
                              f"style model's features {self.model.feature_names})")
        try:
            eps = load_episodes(cfg.prior_data, ",".join(self.model.feature_names), None, None)
        except DataError as e:
            raise ConfigError(f"env.commands.prior_data: {e}") from None
        if sum(eps.feature_dims) != self.D:
            raise ConfigError(f"env.commands.prior_data: {cfg.prior_data}: {sum(eps.feature_dims)} feature columns, "
                              f"the style model has {self.D}")
        if frames < 1 or frames > self.T:
            raise ConfigError(f"env.commands.motion_prior.frames: expected 1..{self.T} (the style window), got {frames}")
        # Snippets never cross an episode boundary of the data.
        snippets = [x[i : i + frames] for x in eps.feats for i in range(len(x) - frames + 1)]
        if len(snippets) < 2:
            raise ConfigError(f"env.commands.prior_data: {cfg.prior_data} holds fewer than 2 snippets of {frames} steps")
        data = torch.as_tensor(np.stack(snippets), dtype=torch.float32)

        def current() -> tuple[torch.Tensor, torch.Tensor]:
            # The last frames - 1 stored steps and now: the end of ``window_with_current`` alone.
            return torch.cat([self.window[:, self.T - frames + 1 :], self.features()[:, None]], 1), self.valid >= frames - 1

        try:
            return MotionPrior(cfg.motion_prior, data, self.model.mean, self.model.std, env.num_envs, env.device,
                               current, seed=env.seed)
        except ValueError as e:
            raise ConfigError(f"env.commands.motion_prior: {e}") from None

    # --- features -----------------------------------------------------------------------------
    def features(self) -> torch.Tensor:
        """(num_envs, D) raw per-step motion features of the current env state, in the model's order."""
        return torch.cat([env_feature(self.env, name) for name in self.model.feature_names], -1)

    def window_with_current(self) -> torch.Tensor:
        """(num_envs, T, D) the window ending at the current state (the last T-1 stored steps + now)."""
        return torch.cat([self.window[:, 1:], self.features()[:, None]], 1)

    # --- command interface ---------------------------------------------------------------------
    def _scheduled_gait(self) -> torch.Tensor:
        t = self.env.episode_length_buf.float() * self.env.dt
        seg = (t[:, None] >= self.schedule_t[None]).long().sum(-1).clamp_min(1) - 1
        return self.schedule_g[seg]

    def resample(self, mask: torch.Tensor) -> None:
        """New episode in the worlds of ``mask``: velocity command, style source, empty window."""
        self.velocity.resample(mask)
        n, dev = self.env.num_envs, self.env.device
        n_gaits = len(self.model.gait_names)
        if self.split:
            gait = torch.arange(n, device=dev) % n_gaits
        elif self.schedule is None:
            gait = self._draw_gait(n)
            planner = torch.rand(n, device=dev) < self.cfg.planner_fraction
            gait = torch.where(planner, torch.full_like(gait, PLANNER), gait)
        else:
            gait = self.schedule_g[0].expand(n)
        self.gait.copy_(torch.where(mask, gait, self.gait))
        if self.start_frames is not None:
            # Planner worlds start in a random gait; the planner then proposes a code from that state.
            start_gait = torch.where(self.gait == PLANNER, torch.randint(n_gaits, (n,), device=dev), self.gait)
            self.start_gait.copy_(torch.where(mask, start_gait, self.start_gait))
            self.start_frame.copy_(torch.where(mask, self.start_frames.draw(start_gait), self.start_frame))
            use = torch.rand(n, device=dev) < self.cfg.start_from_data
            self.starts_in_data.copy_(torch.where(mask, use, self.starts_in_data))
        self.valid.masked_fill_(mask, 0)
        self.next_draw.masked_fill_(mask, 0.0)

    def _draw_library(self, due: torch.Tensor) -> None:
        lib_gait = self.gait.clamp_min(0)
        code = self.model.sample_library(lib_gait)
        take = due & (self.gait != PLANNER)
        self.style.copy_(torch.where(take[:, None, None], code, self.style))
        lo, hi = self.cfg.library_hold_s
        hold = lo + (hi - lo) * torch.rand(self.env.num_envs, device=self.env.device)
        self.next_draw.copy_(torch.where(take, hold, self.next_draw))

    def cluster_gait(self) -> torch.Tensor:
        """(num_envs,) the gait whose library is the commanded style's cluster: a library world's own,
        a planner world's planned code's (``planned_gait``)."""
        return torch.where(self.gait == PLANNER, self.planned_gait, self.gait)

    def style_cluster(self) -> tuple[torch.Tensor, torch.Tensor]:
        """The commanded style as a set of codes: (codes (num_envs, M, n_codes) class ids, valid (num_envs, M)):
        the library of ``cluster_gait``, so any code of that gait's cluster fits.

        A planner world's set is its planned code's gait's library, not the planned code alone: that
        code describes the window that starts at the planning step, while the reward scores the window
        that ends now. On held-out data followed exactly, the planned code's own agreement has a median
        of 0.00 at 0, 12 and 18 steps after the plan and 0.12-0.30 at 23; its gait's library earns
        0.51-0.79 at every lag. The gait keeps what the planner chose and lets the phase be the motion's."""
        gait = self.cluster_gait()
        return self.model.library[gait], self.model.library_weights[gait] > 0

    def style_motion_distance(self, window: torch.Tensor) -> torch.Tensor:
        """(num_envs,) ``StyleModel.motion_distance`` from raw windows (num_envs, T, D) to the nearest
        decoded window of the commanded style's cluster (``style_cluster``), the feature groups weighted
        by ``motion_weights``."""
        m = self.model
        gait = self.cluster_gait()
        per_code = m.library_motion_distance(window, self.motion_feature_weight)  # (n, G, M)
        per_code = per_code.gather(1, gait[:, None, None].expand(-1, 1, per_code.shape[2])).squeeze(1)
        return per_code.masked_fill(m.library_weights[gait] <= 0, math.inf).min(-1).values

    def step(self, dt: float) -> None:
        env = self.env
        self.velocity.step(dt)
        feat = self.features()
        rolled = torch.cat([self.window[:, 1:], feat[:, None]], 1)
        # A world reset in this step holds its terminal state in ``feat``: it starts counting afresh,
        # unless its new episode started in data with the frame's history (``start_with_history``):
        # reset_to_style_data has just written that history into the window, which stays.
        fresh = torch.zeros_like(self.valid)
        if self.keeps_history:
            kept = env.reset_buf & self.starts_in_data
            rolled = torch.where(kept[:, None, None], self.window, rolled)
            fresh = torch.where(kept, torch.full_like(self.valid, self.T - 1), fresh)
        self.window.copy_(rolled)
        self.valid.copy_(torch.where(env.reset_buf, fresh, (self.valid + 1).clamp_max(self.T)))
        if self.motion_prior is not None:
            # The snippet the reward just scored (the window's end, before this step's resets restarted it);
            # not a data history just written into the window.
            frames = self.motion_prior.cfg.frames
            self.motion_prior.record(self.window[:, -frames:], (self.valid >= frames) & ~env.reset_buf)
        self.next_draw.sub_(dt)  # in place: under torch.compile "-=" on an attribute rebinds it
        if self.schedule is not None:
            gait = self._scheduled_gait()
            switched = gait != self.gait
            self.gait.copy_(gait)
            self.next_draw.masked_fill_(switched, 0.0)
        due = self.next_draw <= 0
        self._draw_library(due)
        if self._uses_planner:
            # Reset worlds wait one step: their env state is refreshed only after this call.
            self._plan(due & (self.gait == PLANNER) & ~env.reset_buf, feat)

    def _plan(self, plan_now: torch.Tensor, feat: torch.Tensor) -> None:
        """New planned codes for up to ``planner_batch`` worlds of ``plan_now`` (num_envs,), the most
        overdue first; ``feat`` (num_envs, D) the current features. A fixed number of worlds is planned
        whether or not that many are due, so the step has the same shapes every time and needs no
        host sync to know how many are."""
        if self.planner_batch < self.env.num_envs:
            overdue = torch.where(plan_now, -self.next_draw, torch.full_like(self.next_draw, -math.inf))
            worlds = torch.topk(overdue, self.planner_batch, sorted=False).indices  # (planner_batch,)
        else:
            worlds = torch.arange(self.env.num_envs, device=feat.device)
        chosen = plan_now[worlds]
        code = self.model.plan(feat[worlds], self.command[worlds], K=self.cfg.planner_k,
                               temperature=self.cfg.planner_temperature)
        self.style[worlds] = torch.where(chosen[:, None, None], code, self.style[worlds])
        self.planned_gait[worlds] = torch.where(chosen, self.model.gait_of(code), self.planned_gait[worlds])
        interval = torch.full_like(self.next_draw[worlds], self.cfg.planning_interval_s)
        self.next_draw[worlds] = torch.where(chosen, interval, self.next_draw[worlds])

    def ranges(self) -> dict:
        r = self.velocity.ranges()
        # The style code is a second command input (the ``style_code`` observation term): one-hot slots.
        r["style_code"] = {"name": "style_code", "dim": self.model.code_dim, "range": [0.0, 1.0],
                           "n_codes": self.model.n_codes, "n_classes": self.model.n_classes,
                           "gaits": self.model.gait_names}
        return r


def env_feature(env: LeggedEnv, name: str) -> torch.Tensor:
    """(num_envs, d) the env's measurement of the per-step data feature ``name`` (same units as the data)."""
    if name == "joint_pos":
        return env.joint_pos
    if name == "joint_vel":
        return env.joint_vel
    if name in ("base_lin_vel_b", "base_lin_vel"):
        return env.base_lin_vel_b
    if name == "base_ang_vel_b":
        return env.base_ang_vel_b
    if name == "projected_gravity":
        return env.projected_gravity_b
    if name == "base_height":
        return env.base_pos_w[:, 2:3]
    if name == "foot_contact":
        return env.feet_contact.float()
    raise ValueError(f"style model feature {name!r} has no env counterpart; known: joint_pos, joint_vel, "
                     "base_lin_vel_b, base_ang_vel_b, projected_gravity, base_height, foot_contact")
