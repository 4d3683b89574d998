"""Where the GPU time of one env step goes: kernels grouped by origin, from the CUDA profiler.

    python3 experiments/bench/profile_step.py TASK NUM_ENVS OUT.json [key=value ...]

Steps the env with a zero policy (eager first, then the captured step when
``env.capture_step=true`` is given), records 20 steps with torch.profiler (CUPTI sees kernels inside
CUDA graphs too) and writes the GPU time per step of the top kernels and of three groups: MuJoCo
Warp physics (kernels Warp compiled), the step's torch work, and memory copies/sets. Run on the
GPU machine; on CPU it only reports host time.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict

import torch
from torch.profiler import ProfilerActivity, profile

from legged_lab.runner import load_run_cfg, make_env

STEPS = 20


def _group(name: str) -> str:
    lowered = name.lower()
    if "memcpy" in lowered or "memset" in lowered:
        return "memory"
    # Warp names its kernels after the Python function plus a hash, with a "_cuda_kernel_forward" tail.
    if "kernel_forward" in lowered or "warp" in lowered:
        return "warp (physics, resets)"
    return "torch (actuator, terms)"


def main(task: str, num_envs: int, out: str, overrides: list[str]) -> dict:
    cfg = load_run_cfg([f"task={task}", f"env.num_envs={num_envs}", *overrides])
    env = make_env(cfg)
    actions = torch.zeros(env.num_envs, env.num_actions, device=env.device)
    for _ in range(10):  # compile, capture
        env.step(actions)
    cuda = env.device.type == "cuda"
    if cuda:
        torch.cuda.synchronize(env.device)
    activities = [ProfilerActivity.CPU] + ([ProfilerActivity.CUDA] if cuda else [])
    with profile(activities=activities) as prof:
        for _ in range(STEPS):
            env.step(actions)
        if cuda:
            torch.cuda.synchronize(env.device)
    kernels = [e for e in prof.key_averages() if getattr(e, "device_type", None) is not None
               and str(e.device_type).endswith("CUDA") and e.self_device_time_total > 0]
    groups: dict[str, float] = defaultdict(float)
    for e in kernels:
        groups[_group(e.key)] += e.self_device_time_total / STEPS / 1e3
    top = sorted(kernels, key=lambda e: -e.self_device_time_total)[:40]
    result = {
        "task": task, "num_envs": num_envs, "captured": env._step_graph is not None,
        "capture_mode": env._step_graph.mode if env._step_graph is not None else None,
        "gpu": torch.cuda.get_device_name(env.device) if cuda else "",
        "gpu_ms_per_step_by_group": dict(groups),
        "gpu_ms_per_step_total": sum(groups.values()),
        "top_kernels": [{"name": e.key[:120], "ms_per_step": e.self_device_time_total / STEPS / 1e3,
                         "calls_per_step": e.count / STEPS} for e in top],
        "host_ms_per_step": sum(e.self_cpu_time_total for e in prof.key_averages()) / STEPS / 1e3,
        "command": "python3 experiments/bench/profile_step.py " + " ".join(sys.argv[1:]),
    }
    if cuda and env._step_graph is not None and env._step_graph.mode == "split":
        # each captured torch graph alone (no physics between), to tell which part of the step costs
        result["torch_graph_parts"] = {}
        for part, graph in zip(("pre", "actuator_substep", "post"), env._step_graph.graphs):
            torch.cuda.synchronize(env.device)
            with profile(activities=activities) as part_prof:
                for _ in range(STEPS):
                    graph.replay()
                torch.cuda.synchronize(env.device)
            part_kernels = [e for e in part_prof.key_averages() if str(getattr(e, "device_type", "")).endswith("CUDA")
                            and e.self_device_time_total > 0]
            result["torch_graph_parts"][part] = {
                "gpu_ms_per_replay": sum(e.self_device_time_total for e in part_kernels) / STEPS / 1e3,
                "kernels_per_replay": sum(e.count for e in part_kernels) / STEPS,
                "top_kernels": [{"name": e.key[:120], "ms_per_replay": e.self_device_time_total / STEPS / 1e3,
                                 "calls_per_replay": e.count / STEPS}
                                for e in sorted(part_kernels, key=lambda e: -e.self_device_time_total)[:30]]}
    with open(out, "w") as f:
        json.dump(result, f, indent=2)
    print(json.dumps({k: result[k] for k in ("captured", "capture_mode", "gpu_ms_per_step_by_group",
                                             "gpu_ms_per_step_total")}))
    for k in result["top_kernels"][:8]:
        print(f"  {k['ms_per_step']:.3f} ms/step in {k['calls_per_step']:.0f} calls: {k['name'][:90]}")
    for part, info in result.get("torch_graph_parts", {}).items():
        print(f"{part}: {info['gpu_ms_per_replay']:.3f} ms per replay in {info['kernels_per_replay']:.0f} kernels")
    return result


if __name__ == "__main__":
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4:])
