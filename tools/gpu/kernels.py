"""MuJoCo Warp kernels compiled ahead of time for the GPU's architecture, on a machine without a GPU.

NVRTC ships with warp-lang, so the CUDA binaries of a task's kernels can be built here and carried
to a fresh GPU machine, which then loads them instead of spending minutes of device time compiling.
"""

from __future__ import annotations

import os
import sys
import tarfile
import tempfile
import time
from collections.abc import Callable, Sequence


def compile_kernels(out: str, tasks: Sequence[str], arch: int = 90, log: Callable[[str], None] = print) -> int:
    """Compile the Warp modules that ``tasks`` load for ``sm_{arch}`` (90: H100 and H200) and pack the
    binaries (``*.sm{arch}.cubin`` and their ``.meta``) into the gzip'd tar ``out``, laid out as Warp's
    kernel cache: extract it into ``$WARP_CACHE_PATH/<warp version>`` on the GPU machine. Returns the
    number of modules compiled.

    Each task's env is stepped on the CPU with 4 worlds first, which defines and hashes the
    model-specific kernels. Warp must not have been imported before: its cache path is set here."""
    if "warp" in sys.modules:
        raise RuntimeError("compile_kernels sets Warp's cache path, so it must run before warp is imported")
    os.environ["WARP_CACHE_PATH"] = tempfile.mkdtemp(prefix="warp_aot_")
    import torch
    import warp as wp
    from warp._src import context as warp_context

    from legged_lab import registry
    from legged_lab.envs.env import LeggedEnv

    for task in tasks:
        cfg = registry.get(task).env_cfg()
        cfg.num_envs = 4
        env = LeggedEnv(cfg, device="cpu", seed=0)
        actions = torch.zeros(env.num_envs, env.num_actions)
        for _ in range(3):
            env.step(actions)
        env.reset()
        log(f"{task}: stepped")
    start, compiled = time.perf_counter(), 0
    for module in list(warp_context.user_modules.values()):
        try:
            wp.compile_aot_module(module, device=None, arch=arch)
            compiled += 1
        except RuntimeError as e:  # modules of functions only (no kernels) have nothing to compile
            if "No compilable kernels" not in str(e):
                raise
    suffix = f".sm{arch}.cubin"
    cache = wp.config.kernel_cache_dir  # WARP_CACHE_PATH plus Warp's version
    with tarfile.open(out, "w:gz") as tar:
        for folder in sorted(os.listdir(cache)):
            path = os.path.join(cache, folder)
            if not os.path.isdir(path) or not any(f.endswith(suffix) for f in os.listdir(path)):
                continue
            for name in os.listdir(path):
                if name.endswith((suffix, ".meta")):
                    tar.add(os.path.join(path, name), arcname=f"{folder}/{name}")
    log(f"{compiled} modules compiled for sm_{arch} in {time.perf_counter() - start:.0f} s -> {out} "
        f"({os.path.getsize(out) / 2**20:.1f} MiB)")
    return compiled
