"""env-steps/s of mjlab's flat Go1 velocity task with a zero policy, timed like legged_lab.bench.

mjlab (1.6, with its own mujoco / mujoco-warp 3.11 and rsl-rl-lib 5.4.2) is installed on its own,
in a folder MJLAB_SITE that comes first on PYTHONPATH for this process only (gpu_bench.sh installs
it on the GPU machine); none of its code is in this repository. Usage:

    PYTHONPATH=$MJLAB_SITE:$PYTHONPATH python3 experiments/bench/mjlab_bench.py 4096 cuda OUT.json

Two modules mjlab imports at package load are replaced by empty ones, because the benchmark never
reaches them and the GPU machine has no network to bring them: ``wandb`` (run logging) and
``mediapy`` (video writing). Nothing the env step calls is replaced.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
import types
from importlib.metadata import version

TASK = "Mjlab-Velocity-Flat-Unitree-Go1"


def _stub_unused_modules() -> None:
    sys.modules.setdefault("wandb", types.ModuleType("wandb"))
    media = types.ModuleType("mediapy")
    media.set_ffmpeg = lambda *args, **kwargs: None
    sys.modules.setdefault("mediapy", media)


def main(num_envs: int, device: str, out: str, steps: int = 100, repeats: int = 5) -> dict:
    _stub_unused_modules()
    import mjlab.tasks  # noqa: F401  (registers the tasks)
    import torch
    from mjlab.envs import ManagerBasedRlEnv
    from mjlab.tasks.registry import load_env_cfg

    cfg = load_env_cfg(TASK)
    cfg.scene.num_envs = num_envs
    env = ManagerBasedRlEnv(cfg=cfg, device=device)
    env.reset()
    actions = torch.zeros(env.num_envs, env.action_manager.total_action_dim, device=env.device)

    def sync():
        if torch.device(env.device).type == "cuda":
            torch.cuda.synchronize()

    rates = []
    with torch.inference_mode():
        for _ in range(10):  # warm-up: kernel compilation and graph capture
            env.step(actions)
        for _ in range(repeats):
            sync()
            t0 = time.perf_counter()
            for _ in range(steps):
                env.step(actions)
            sync()
            rates.append(steps * num_envs / (time.perf_counter() - t0))
    result = {
        "task": TASK,
        "num_envs": num_envs,
        "device": device,
        "gpu": torch.cuda.get_device_name() if device.startswith("cuda") else "",
        "decimation": cfg.decimation,
        "physics_timestep_s": cfg.sim.mujoco.timestep,
        "mjlab_env_steps_per_s": statistics.median(rates),
        "mjlab_env_physics_steps_per_s": statistics.median(rates) * cfg.decimation,
        "repeats": rates,
        "versions": {p: version(p) for p in ("mjlab", "mujoco", "mujoco-warp", "warp-lang", "torch")},
        "command": "python3 experiments/bench/mjlab_bench.py " + " ".join(sys.argv[1:]),
    }
    with open(out, "w") as f:
        json.dump(result, f, indent=2)
    print(f"mjlab {TASK}: {result['mjlab_env_steps_per_s']:.4g} env-steps/s at {num_envs} envs on {device}")
    return result


if __name__ == "__main__":
    if len(sys.argv) < 4:
        sys.exit("usage: mjlab_bench.py NUM_ENVS DEVICE OUT.json [STEPS] [REPEATS]")
    main(int(sys.argv[1]), sys.argv[2], sys.argv[3], *(int(a) for a in sys.argv[4:6]))
