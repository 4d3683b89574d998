"""The fitter's search space over the effect catalogue.

The effect types, their parameters, units, contract form and how values reach the model and the
actuator are the catalogue's (``legged_lab.effects``). What is the fitter's own is here: per effect
type, the bounds of each flat parameter (searched in a normalized [0, 1] coordinate, log-scaled
where the range spans decades), whether it is tried only with a floating base, and which localized
mismatch signatures suggest it. ``apply``, ``to_contract``, ``from_contract`` and
``apply_contract`` are the catalogue's, at the replay's physics step ``DT``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from legged_lab import effects as catalogue
from legged_lab.effects import EFFECT_TYPES, ModelParams, nominal_params

__all__ = ["DT", "EFFECTS", "Bound", "ModelParams", "SearchSpace", "apply", "apply_contract", "from_contract",
           "nominal_params", "to_contract", "unit_bounds"]

DT = 0.002
"""s, the replay's physics step: latencies are whole steps of it."""


@dataclass(frozen=True)
class Bound:
    lo: float
    hi: float
    log: bool = False

    def to_unit(self, v):
        v = np.clip(v, self.lo, self.hi)
        if self.log:
            return (np.log(v) - math.log(self.lo)) / (math.log(self.hi) - math.log(self.lo))
        return (v - self.lo) / (self.hi - self.lo)

    def from_unit(self, u):
        u = np.clip(u, 0.0, 1.0)
        if self.log:
            return np.exp(math.log(self.lo) + u * (math.log(self.hi) - math.log(self.lo)))
        return self.lo + u * (self.hi - self.lo)


@dataclass(frozen=True)
class SearchSpace:
    """How the fitter searches one catalogue effect type."""

    name: str
    bounds: tuple[Bound, ...]        # one per entry of the catalogue's flat_names
    signature: str                   # plain words: where its mismatch shows
    regimes: tuple[str, ...] = ()    # localization regimes that suggest it
    floating_only: bool = False      # tried only with a floating base (the feet on the ground)

    def __post_init__(self):
        if len(self.bounds) != len(EFFECT_TYPES[self.name].flat_names):
            raise ValueError(f"{self.name}: one bound per parameter {EFFECT_TYPES[self.name].flat_names}")

    @property
    def per_joint(self) -> bool:
        return EFFECT_TYPES[self.name].per_joint

    @property
    def params(self) -> tuple[str, ...]:
        """The flat parameter names (per joint for a per-joint effect)."""
        return EFFECT_TYPES[self.name].flat_names

    def n_params(self, joints: list[str]) -> int:
        return len(self.params) * (len(joints) if self.per_joint else 1)


EFFECTS: dict[str, SearchSpace] = {e.name: e for e in [
    SearchSpace("coulomb_friction", (Bound(0.0, 3.0),),
                "a torque-independent lag at velocity reversals and a dead zone in slow tracking",
                ("velocity reversals", "low speed")),
    SearchSpace("viscous_damping", (Bound(0.05, 10.0, log=True),),
                "a tracking lag and effort error that grow with joint speed", ("high speed",)),
    SearchSpace("armature", (Bound(0.002, 0.1, log=True),),
                "errors that grow with joint acceleration (overshoot and ringing after steps)", ("high speed",)),
    SearchSpace("backlash", (Bound(0.0, 0.12),),
                "a position offset that flips with the torque sign", ("torque sign", "velocity reversals")),
    SearchSpace("encoder_offset", (Bound(-0.12, 0.12),),
                "a constant position bias: the gravity torque at rest does not match the measured pose",
                ("low speed",)),
    SearchSpace("motor_strength", (Bound(0.4, 1.3),),
                "delivered effort a constant fraction of the PD law's torque", ("torque sign",)),
    SearchSpace("torque_speed_limit", (Bound(5.0, 45.0), Bound(4.0, 60.0, log=True)),
                "effort clipped at high speed, falling off linearly with speed", ("high speed",)),
    SearchSpace("actuator_latency", (Bound(0.0, 0.03),),
                "a constant time lag of the response behind the commands", ("high speed",)),
    SearchSpace("pd_gain_scale", (Bound(0.5, 1.6), Bound(0.4, 2.5, log=True)),
                "stiffness and damping of the tracking response scaled on every joint", ()),
    SearchSpace("payload", (Bound(0.0, 5.0), Bound(-0.15, 0.15), Bound(-0.1, 0.1), Bound(-0.1, 0.1)),
                "stance torques higher than the model's, biased towards the loaded side", ("stance",),
                floating_only=True),
    SearchSpace("foot_friction", (Bound(0.1, 1.5, log=True),),
                "feet that slide under tangential load", ("stance",), floating_only=True),
]}
"""Effect type -> its search space, in the catalogue's order (the screening order)."""


def apply(mp: ModelParams, typ: str, joint_idx: list[int], values) -> ModelParams:
    """A copy of ``mp`` with effect ``typ`` at ``values`` (flat vector, see ``SearchSpace.params``)."""
    return catalogue.apply(mp, typ, joint_idx, values, DT)


def to_contract(typ: str, joints: list[str], values, all_joints: bool = False) -> dict:
    """The contract's json form of a fitted effect."""
    return catalogue.to_contract(typ, joints, values, DT, all_joints)


def from_contract(effect: dict, joint_names: list[str]) -> tuple[list[int], np.ndarray]:
    """(joint indices, flat values) of a contract effect (inverse of ``to_contract``)."""
    return catalogue.from_contract(effect, joint_names)


def apply_contract(mp: ModelParams, effects: list[dict], joint_names: list[str]) -> ModelParams:
    return catalogue.apply_contract(mp, effects, joint_names, DT)


def unit_bounds(typ: str, n_joints: int) -> list[Bound]:
    et = EFFECTS[typ]
    return list(et.bounds) * (n_joints if et.per_joint else 1)
