"""GPU check before a long run: the captured decimation loop equals the eager one, and how fast
velocity-go1 steps with a zero policy. Prints a small table; writes $OUT/gpu_smoke.json."""

import json
import os
import time

import torch

from legged_lab import registry
from legged_lab.envs.env import LeggedEnv


def make(num_envs, capture):
    cfg = registry.get("velocity-go1").env_cfg()
    cfg.num_envs = num_envs
    cfg.capture_graph = capture
    cfg.events.pop("push")
    return LeggedEnv(cfg, device="cuda", seed=0)


def steps_per_s(env, n=100):
    actions = torch.zeros(env.num_envs, env.num_actions, device=env.device)
    for _ in range(10):
        env.step(actions)
    torch.cuda.synchronize()
    t0 = time.perf_counter()
    for _ in range(n):
        env.step(actions)
    torch.cuda.synchronize()
    return n * env.num_envs / (time.perf_counter() - t0)


out = {"gpu": torch.cuda.get_device_name(0)}
eager, graph = make(64, False), make(64, True)
gen = torch.Generator(device="cuda").manual_seed(0)
for env in (eager, graph):
    env.sim.qpos.copy_(eager.sim.qpos)
    env.sim.qvel.copy_(eager.sim.qvel)
diffs = []
for _ in range(5):
    a = 0.3 * torch.randn(64, 12, device="cuda", generator=gen)
    eager.step(a)
    graph.step(a)
    diffs.append(float((eager.sim.qpos - graph.sim.qpos).abs().max()))
out["graph_vs_eager_max_qpos_diff"] = diffs
for n in (4096, 8192):
    env = make(n, True)
    out[f"env_steps_per_s_{n}"] = steps_per_s(env)
    del env
print(json.dumps(out, indent=1))
os.makedirs(os.environ.get("OUT", "."), exist_ok=True)
with open(os.path.join(os.environ.get("OUT", "."), "gpu_smoke.json"), "w") as f:
    json.dump(out, f, indent=1)
