"""Ground contact flags from MuJoCo Warp's shared contact array."""

import mujoco
import numpy as np
import torch

from legged_lab.sim.simulation import Simulation

_SCENE = """
<mujoco>
  <option timestep="0.002"/>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 .1"/>
    <body name="a" pos="0 0 .2"><freejoint/><geom type="sphere" size=".1"/>
      <body name="b" pos=".3 0 0"><joint type="hinge" axis="0 1 0"/><geom type="sphere" size=".05"/></body>
    </body>
    <body name="c" pos="2 0 .5"><freejoint/><geom type="box" size=".1 .1 .1"/></body>
  </worldbody>
</mujoco>"""


def test_body_ground_contact_matches_a_loop_over_contacts():
    model = mujoco.MjModel.from_xml_string(_SCENE)
    sim = Simulation(model, num_worlds=5, device="cpu", nconmax=16, njmax=64)
    rng = np.random.default_rng(0)
    # Worlds at different heights: some bodies rest on the floor, others are in the air.
    qpos = torch.as_tensor(np.tile(model.qpos0, (5, 1)), dtype=torch.float32)
    qpos[:, 2] = torch.as_tensor(rng.uniform(0.05, 0.4, 5))
    qpos[:, 10] = torch.as_tensor(rng.uniform(0.05, 0.3, 5))
    sim.qpos.copy_(qpos)
    sim.forward()
    for _ in range(3):
        sim.physics_step()
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    touch = sim.body_ground_contact(floor, threshold=0.0)
    expected = np.zeros((5, model.nbody), dtype=bool)
    for i in range(int(sim.nacon.item())):
        g0, g1 = sim.contact_geom[i].tolist()
        if floor in (g0, g1) and sim.contact_dist[i].item() < 0.0:
            other = g1 if g0 == floor else g0
            expected[sim.contact_worldid[i].item(), model.geom_bodyid[other]] = True
    assert touch.shape == (5, model.nbody) and touch.dtype == torch.bool
    assert expected.any() and not expected.all(), "the scene should mix touching and flying bodies"
    np.testing.assert_array_equal(touch.numpy(), expected)
