"""Compile the MuJoCo Warp kernels of some tasks for the GPU's architecture here, on a machine
without a GPU (NVRTC ships with warp-lang), so that a fresh GPU machine loads them instead of
spending ~2 minutes compiling (its device time is scarce).

    python experiments/gpu/aot_kernels.py OUT.tgz [--arch 90] TASK [TASK ...]

Steps each task's env on the CPU (which defines and hashes the model-specific kernels), compiles
every loaded Warp module for ``sm_ARCH`` into a scratch kernel cache and packs the CUDA binaries
(``*.sm{ARCH}.cubin`` and their ``.meta``) into OUT.tgz, laid out as Warp's kernel cache: extract
it into ``$WARP_CACHE_PATH/<warp version>`` on the GPU machine (experiments/gpu/session.sh install).
"""

from __future__ import annotations

import argparse
import os
import sys
import tarfile
import tempfile
import time


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("tasks", nargs="+")
    ap.add_argument("--arch", type=int, default=90, help="SM version: 90 for H100 and H200")
    args = ap.parse_args()
    cache = tempfile.mkdtemp(prefix="warp_aot_")
    os.environ["WARP_CACHE_PATH"] = cache
    import torch
    import warp as wp
    from warp._src import context as warp_context

    from legged_lab import registry
    from legged_lab.envs.env import LeggedEnv

    for task in args.tasks:
        cfg = registry.get(task).env_cfg()
        cfg.num_envs = 4
        env = LeggedEnv(cfg, device="cpu", seed=0)
        actions = torch.zeros(env.num_envs, env.num_actions)
        for _ in range(3):
            env.step(actions)
        env.reset()
        print(f"{task}: stepped", flush=True)
    start, compiled = time.perf_counter(), 0
    for module in list(warp_context.user_modules.values()):
        try:
            wp.compile_aot_module(module, device=None, arch=args.arch)
            compiled += 1
        except RuntimeError as e:  # modules of functions only (no kernels) have nothing to compile
            if "No compilable kernels" not in str(e):
                raise
    suffix = f".sm{args.arch}.cubin"
    cache = wp.config.kernel_cache_dir  # WARP_CACHE_PATH plus Warp's version
    with tarfile.open(args.out, "w:gz") as tar:
        for folder in sorted(os.listdir(cache)):
            path = os.path.join(cache, folder)
            if not os.path.isdir(path) or not any(f.endswith(suffix) for f in os.listdir(path)):
                continue
            for name in os.listdir(path):
                if name.endswith((suffix, ".meta")):
                    tar.add(os.path.join(path, name), arcname=f"{folder}/{name}")
    print(f"{compiled} modules compiled for sm_{args.arch} in {time.perf_counter() - start:.0f} s -> {args.out} "
          f"({os.path.getsize(args.out) / 2**20:.1f} MiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
