"""How the model-level effects reach MuJoCo: the ``MjSpec`` of a scene (training) and the per-world
fields of a ``Simulation`` (the calibrator's candidates, one model per world).

* ``coulomb_friction``, ``viscous_damping``, ``armature``: the joint's ``frictionloss``, the linear
  term of its ``damping``, its ``armature`` (per world: ``dof_<field>``);
* ``payload``: the base body's mass, COM and diagonal inertia (``payload_inertial``);
* ``foot_friction``: the sliding coefficient of the foot geoms (``foot_geom_ids``).

Both places use the same formulas, so a calibrated scene and the fitted candidate are one model.
"""

from __future__ import annotations

import mujoco
import numpy as np
import torch

from legged_lab.effects.catalogue import EFFECT_TYPES, CalibrationError
from legged_lab.effects.params import ModelParams

JOINT_TYPES = tuple(n for n, e in EFFECT_TYPES.items() if e.place == "model" and e.per_joint)
"""Model effects that are a MuJoCo joint attribute, named by the parameter's ``field``."""


def payload_inertial(mass0: float, ipos0, iquat0, inertia0, mass: float, com) -> tuple[float, np.ndarray, np.ndarray]:
    """Base body inertial after adding a point ``mass`` (kg) at ``com`` (base frame, m).

    Returns ``(mass, ipos, diag inertia)``; the inertia adds the point mass's parallel-axis terms
    on the diagonal of the body's principal frame (off-diagonal terms are dropped).
    """
    ipos0, com, inertia0 = np.asarray(ipos0, float), np.asarray(com, float), np.asarray(inertia0, float)
    m = mass0 + mass
    ipos = (mass0 * ipos0 + mass * com) / m if m > 0 else ipos0
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.asarray(iquat0, float))
    rot = rot.reshape(3, 3)  # principal frame -> body frame
    inertia = inertia0.copy()
    for point, pm in ((ipos0, mass0), (com, mass)):
        r = rot.T @ (point - ipos)
        inertia += pm * (r @ r - r * r)
    return m, ipos, inertia


def foot_geom_ids(model: mujoco.MjModel, robot) -> list[int]:
    """Geoms that are the feet: the contact geoms of ``robot.foot_bodies`` that are spheres (the
    foot pads), or all their collision geoms if none is a sphere."""
    ids = []
    for name in robot.foot_bodies:
        b = model.body(name).id
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b and model.geom_contype[g] | model.geom_conaffinity[g]]
        spheres = [g for g in geoms if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
        ids += spheres or geoms
    return ids


def apply_model_effects(spec: mujoco.MjSpec, robot, effects: list[dict]) -> None:
    """Write the model-level effects of a validated effect list into ``spec``."""
    for e in effects:
        typ, p = e["type"], e["params"]
        if typ in JOINT_TYPES:
            attr = EFFECT_TYPES[typ].params[0].field
            for j in e["joints"]:
                joint = spec.joint(j)
                if attr == "damping":
                    # MuJoCo 4 keeps joint damping as a polynomial [linear, quadratic, cubic];
                    # the calibrated viscous coefficient is the linear term.
                    damping = np.array(joint.damping, dtype=float)
                    damping[0] = float(p[j])
                    joint.damping = damping
                else:
                    setattr(joint, attr, float(p[j]))
        elif typ == "payload":
            body = spec.body(robot.base_body)
            model = spec.compile()
            b = model.body(robot.base_body).id
            m, ipos, inertia = payload_inertial(model.body_mass[b], model.body_ipos[b], model.body_iquat[b],
                                                model.body_inertia[b], p["mass"], p["com"])
            body.explicitinertial = True
            body.mass = float(m)
            body.ipos = ipos
            body.iquat = model.body_iquat[b].copy()
            body.inertia = inertia
            body.fullinertia = np.full(6, np.nan)
        elif typ == "foot_friction":
            model = spec.compile()
            for g in foot_geom_ids(model, robot):
                geom = spec.geom(model.geom(g).name) if model.geom(g).name else None
                if geom is None:
                    raise CalibrationError(f"foot_friction: foot geom {g} of robot {robot.name!r} has no name")
                fr = np.array(geom.friction, dtype=float)
                fr[0] = float(p["mu"])
                geom.friction = fr


class WorldModelFields:
    """Writes one ``ModelParams`` per world into a ``Simulation``'s batched fields.

    The simulation needs the batched fields ``dof_frictionloss``, ``dof_damping``, ``dof_armature``
    and, with ``floating`` (payload, foot friction), ``body_mass``, ``body_ipos``, ``body_inertia``
    and ``geom_friction`` (``WorldModelFields.fields(floating)``).
    """

    def __init__(self, mj_model: mujoco.MjModel, robot, joint_dofs, floating: bool):
        self.floating = floating
        self.dofs = joint_dofs
        if floating:
            self.base_id = mj_model.body(robot.base_body).id
            self.feet = foot_geom_ids(mj_model, robot)
            b = self.base_id
            self.base_inertial0 = (float(mj_model.body_mass[b]), mj_model.body_ipos[b].copy(),
                                   mj_model.body_iquat[b].copy(), mj_model.body_inertia[b].copy())
            self.foot_mu0 = float(mj_model.geom_friction[self.feet[0], 0]) if self.feet else 1.0

    @staticmethod
    def fields(floating: bool) -> list[str]:
        """The batched fields ``write`` sets."""
        joint = [f"dof_{EFFECT_TYPES[t].params[0].field}" for t in JOINT_TYPES]
        return joint + (["body_mass", "body_ipos", "body_inertia", "geom_friction"] if floating else [])

    def write(self, sim, params: list[ModelParams]) -> None:
        """World w gets ``params[w]`` (len = the simulation's worlds); then commits the fields."""
        f = lambda xs: torch.as_tensor(np.stack(xs), dtype=torch.float32, device=sim.device)
        for t in JOINT_TYPES:
            attr = EFFECT_TYPES[t].params[0].field
            sim.field(f"dof_{attr}")[:, self.dofs] = f([getattr(p, attr) for p in params])
        if self.floating:
            m0, ipos0, iquat0, inertia0 = self.base_inertial0
            inert = [payload_inertial(m0, ipos0, iquat0, inertia0, p.payload_mass, p.payload_com) for p in params]
            sim.field("body_mass")[:, self.base_id] = f([np.float64(x[0]) for x in inert])
            sim.field("body_ipos")[:, self.base_id] = f([x[1] for x in inert])
            sim.field("body_inertia")[:, self.base_id] = f([x[2] for x in inert])
            mu = f([np.full(len(self.feet), self.foot_mu0 if p.foot_mu is None else p.foot_mu) for p in params])
            sim.field("geom_friction")[:, self.feet, 0] = mu
        sim.commit_fields()
