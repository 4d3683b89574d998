"""python -m legged_lab.bench task=NAME [env.num_envs=N] [repeats=5] [bench_steps=100] [out=out/bench]

Measures, in one run on one device:
1. raw MuJoCo Warp physics steps/s of the task's scene: the graph-captured ``step`` launches alone,
   timed inside the env's zero-policy rollout (same model, worlds, states, contacts and solver
   settings), plus a stand-alone loop of the same graph for reference;
2. the task's env-steps/s with a zero policy, and the physics steps/s that implies
   (env-steps x decimation), with their ratio to (1); (1) and (2) alternate in adjacent blocks of
   one rollout and the ratio is the median of the pairs' ratios (``paired_rates``);
3. env-steps/s of full PPO iterations (collection plus update) and the split between the two.
Medians over ``repeats`` after warm-up and capture. Writes ``bench_TASK_N_DEVICE.json`` and a
markdown table under ``out``.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from importlib.metadata import version
from pathlib import Path

import torch

from legged_lab.config import ConfigError, parse_overrides
from legged_lab.runner import Runner, help_text, load_run_cfg, make_env
from legged_lab.sim.capture import COMPILED_PARTS
from legged_lab.utils.cli_args import check_creatable, number


def sync_device(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def physics_in_env(env, steps: int, repeats: int) -> list[float]:
    """Physics steps/s of the graph-captured ``mjw.step`` alone, timed inside the env's own rollout.

    The solver's work depends on the contacts, and a loop that holds the last torques lets the
    robots fall, which changes them (on an H100 such a loop can run 2.6 M or 4.2 M steps/s depending on
    where the rollout left the worlds). So each physics launch of the env step is timed by
    itself (CUDA events on the step's stream; the host clock on CPU, where a launch is synchronous):
    the same graph, the same states and contacts the env simulates, resets included."""
    sim = env.sim
    original = sim.physics_step
    shadowed = vars(sim).get("physics_step")  # someone else's wrapper, put back afterwards
    cuda = env.device.type == "cuda"
    n_launch = steps * env.decimation
    marks = [(torch.cuda.Event(enable_timing=True), torch.cuda.Event(enable_timing=True)) if cuda else [0.0, 0.0]
             for _ in range(n_launch)]
    count = [0]

    def timed_step():
        mark = marks[count[0]]
        if cuda:
            mark[0].record()
            original()
            mark[1].record()
        else:
            mark[0] = time.perf_counter()
            original()
            mark[1] = time.perf_counter()
        count[0] += 1

    actions = torch.zeros(env.num_envs, env.num_actions, device=env.device)
    rates = []
    sim.physics_step = timed_step
    try:
        # A captured step replays its physics inside its own graph(s), out of reach of the events:
        # the rollout goes on uncaptured while it is timed (the physics graph is the same).
        with env.stepping_uncaptured():
            for _ in range(repeats):
                count[0] = 0
                for _ in range(steps):
                    env.step(actions)
                sync_device(env.device)
                seconds = sum(a.elapsed_time(b) / 1e3 if cuda else b - a for a, b in marks)
                rates.append(n_launch * env.num_envs / seconds)
    finally:
        if shadowed is None:
            del sim.physics_step  # back to the class's method
        else:
            sim.physics_step = shadowed
    return rates


def raw_physics(env, steps: int, repeats: int) -> list[float]:
    """Physics steps/s of the env's Simulation stepping the captured graph in a loop of its own,
    from the state the env bench left, with the last torques held (the robots drift and may fall:
    a reference figure; ``physics_in_env`` is the one the overhead ratio uses)."""
    sim = env.sim
    if sim._step_graph is None:
        sim.capture_physics()
    start = [t.clone() for t in (sim.qpos, sim.qvel, sim.ctrl, sim.qacc)]
    rates = []
    for _ in range(repeats):
        for view, value in zip((sim.qpos, sim.qvel, sim.ctrl, sim.qacc), start):
            view.copy_(value)
        sim.forward()
        sync_device(env.device)
        t0 = time.perf_counter()
        for _ in range(steps):
            sim.physics_step()
        sync_device(env.device)
        rates.append(steps * env.num_envs / (time.perf_counter() - t0))
    return rates


def env_steps(env, steps: int, repeats: int, warmup: int = 5) -> list[float]:
    actions = torch.zeros(env.num_envs, env.num_actions, device=env.device)
    for _ in range(warmup):
        env.step(actions)
    rates = []
    for _ in range(repeats):
        sync_device(env.device)
        t0 = time.perf_counter()
        for _ in range(steps):
            env.step(actions)
        sync_device(env.device)
        rates.append(steps * env.num_envs / (time.perf_counter() - t0))
    return rates


def paired_rates(env, steps: int, repeats: int, warmup: int = 50) -> tuple[list[float], list[float]]:
    """Env-steps/s and in-env physics steps/s from adjacent blocks of one zero-policy rollout.

    The solver's cost follows the contacts, which drift as the worlds settle and walk, so an env
    block and a physics block far apart in the rollout compare different states (on an H100 three
    env repeats of one run can spread from 465 k to 819 k env-steps/s). Each repeat is ``steps`` env
    steps timed as the product runs them, then the next ``steps`` with each physics launch timed
    (``physics_in_env``); the overhead ratio is taken per pair. Returns ``(env_rates, raw_rates)``,
    one of each per repeat."""
    env_rates, raw_rates = [], []
    env_steps(env, 0, 0, warmup=warmup)  # past the drop onto the ground and the capture
    for _ in range(repeats):
        env_rates += env_steps(env, steps, 1, warmup=0)
        raw_rates += physics_in_env(env, steps, 1)
    return env_rates, raw_rates


def step_graph_ms(env, steps: int, repeats: int) -> list[float] | None:
    """Milliseconds per env step of the captured torch graphs alone (physics launches left out):
    what the step costs beyond its physics. None when the step is not captured in "split" mode
    (CPU, capture off, or one graph that holds the physics too)."""
    graph = env._step_graph
    if graph is None or graph.mode != "split":
        return None
    pre, actuator, post = graph.graphs
    times = []
    for _ in range(repeats):
        sync_device(env.device)
        t0 = time.perf_counter()
        for _ in range(steps):
            pre.replay()
            for _ in range(env.decimation):
                actuator.replay()
            post.replay()
        sync_device(env.device)
        times.append(1e3 * (time.perf_counter() - t0) / steps)
    return times


def ppo_iterations(env, cfg, repeats: int) -> list[dict]:
    """Full PPO iterations, each split into collection and update, and the collection further into
    the env's own steps (timed on the device with events, so no sync is added inside the rollout)
    and the rest (policy inference, rollout storage, rsl-rl's bookkeeping)."""
    runner = Runner(env, cfg.agent, None, str(env.device), cfg.task)
    times = []
    log = runner.logger.log
    cuda = env.device.type == "cuda"
    spans: list = []  # this iteration's env steps: (start, end) events on CUDA, seconds on CPU
    env_step = env.step

    def timed_step(actions):
        if not cuda:
            t0 = time.perf_counter()
            out = env_step(actions)
            spans.append(time.perf_counter() - t0)
            return out
        start, end = torch.cuda.Event(enable_timing=True), torch.cuda.Event(enable_timing=True)
        start.record()
        out = env_step(actions)
        end.record()
        spans.append((start, end))
        return out

    def record(*args, **kwargs):
        sync_device(env.device)
        env_s = sum(s.elapsed_time(e) / 1e3 for s, e in spans) if cuda else sum(spans)
        spans.clear()
        times.append((kwargs["collect_time"], kwargs["learn_time"], env_s))
        log(*args, **kwargs)

    runner.logger.log = record
    env.step = timed_step
    try:
        runner.learn(repeats + 1)
    finally:
        del env.step  # back to the class's step
    collected = cfg.agent.num_steps_per_env * env.num_envs
    return [{"collect_s": c, "learn_s": u, "collect_env_step_s": s, "env_steps_per_s": collected / (c + u)}
            for c, u, s in times[1:]]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    bench_keys = {"repeats": 5, "out": "out/bench", "bench_steps": 100}
    rest = []
    try:
        bench_args = [a for a in argv if a.split("=", 1)[0] not in bench_keys]
        if (text := help_text(bench_args, __doc__, "legged_lab.bench")) is not None:
            print(text)
            return 0
        for key, value in parse_overrides(argv):
            if key in bench_keys:
                bench_keys[key] = value
            else:
                rest.append(f"{key}={json.dumps(value) if not isinstance(value, str) else value}")
        cfg = load_run_cfg(rest)
        repeats, steps = (number(bench_keys, key, 0, integer=True, lowest=0) for key in ("repeats", "bench_steps"))
        check_creatable(str(bench_keys["out"]), "out", folder=True)  # before the minutes of timing
    except (ConfigError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    try:
        env = make_env(cfg)  # a task's command checks its files and settings here
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    dev = env.device
    env_rates, raw_rates = paired_rates(env, steps, repeats)
    pair_ratios = [e * env.decimation / r for e, r in zip(env_rates, raw_rates)]
    standalone_rates = raw_physics(env, steps * env.decimation, repeats)
    graph_ms = step_graph_ms(env, steps, repeats)
    ppo = ppo_iterations(env, cfg, repeats)

    raw = statistics.median(raw_rates)
    env_rate = statistics.median(env_rates)
    implied = env_rate * env.decimation
    result = {
        "task": cfg.task,
        "num_envs": env.num_envs,
        "device": str(dev),
        "gpu": torch.cuda.get_device_name(dev) if dev.type == "cuda" else "",
        "cpu": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],
        "decimation": env.decimation,
        "raw_physics_steps_per_s": raw,
        "raw_physics_method": "graph-captured mjw.step launches timed alone inside the zero-policy rollout",
        "raw_physics_standalone_steps_per_s": statistics.median(standalone_rates),
        "env_steps_per_s": env_rate,
        "env_physics_steps_per_s": implied,
        # median of the per-pair ratios (adjacent blocks, see paired_rates), not the ratio of medians
        "overhead_ratio": statistics.median(pair_ratios),
        "overhead_ratio_method": "median over repeats of env physics / in-env raw physics, adjacent blocks of one rollout",
        "step_captured": env._step_graph is not None,
        "capture_mode": env._step_graph.mode if env._step_graph is not None else None,
        # the parts torch.compile fused (compile_step=true on CUDA); one that fell back to eager is missing
        "step_compiled": [p for p in COMPILED_PARTS if getattr(getattr(env, p), "ok", False)],
        "physics_ms_per_env_step": 1e3 * env.num_envs * env.decimation / raw,
        "env_ms_per_env_step": 1e3 * env.num_envs / env_rate,
        "torch_graphs_ms_per_env_step": statistics.median(graph_ms) if graph_ms else None,
        "ppo_env_steps_per_s": statistics.median(p["env_steps_per_s"] for p in ppo),
        "ppo_collect_s": statistics.median(p["collect_s"] for p in ppo),
        "ppo_learn_s": statistics.median(p["learn_s"] for p in ppo),
        # the env's steps inside the collection, under the policy's actions (not the zero policy's)
        "ppo_collect_env_step_s": statistics.median(p["collect_env_step_s"] for p in ppo),
        "ppo_env_ms_per_env_step": 1e3 * statistics.median(p["collect_env_step_s"] for p in ppo)
        / cfg.agent.num_steps_per_env,
        "repeats": {"raw_physics_steps_per_s": raw_rates, "raw_physics_standalone_steps_per_s": standalone_rates,
                    "env_steps_per_s": env_rates,
                    "overhead_ratio": pair_ratios, "ppo": ppo, "torch_graphs_ms_per_env_step": graph_ms},
        "versions": {p: version(p) for p in ("torch", "mujoco", "mujoco-warp", "warp-lang", "rsl-rl-lib")},
        "command": "python -m legged_lab.bench " + " ".join(argv),
    }
    out = Path(str(bench_keys["out"]))
    out.mkdir(parents=True, exist_ok=True)
    # named after what ran (capture is CUDA-only, and a failed one falls back), not what was asked
    captured = env._step_graph is not None
    stem = (f"bench_{cfg.task}_{env.num_envs}_{dev.type}" + ("" if captured else "_eager")
            + ("_split" if captured and env._step_graph.mode == "split" else ""))
    (out / f"{stem}.json").write_text(json.dumps(result, indent=2) + "\n")
    table = "\n".join(f"| {k} | {v:.4g} |" if isinstance(v, float) else f"| {k} | {v} |"
                      for k, v in result.items() if k not in ("repeats", "versions"))
    (out / f"{stem}.md").write_text(f"# {cfg.task}, {env.num_envs} envs on {dev}\n\n| metric | value |\n|---|---|\n"
                                    f"{table}\n")
    print(f"raw physics {raw:.3g} steps/s | env {env_rate:.3g} env-steps/s = {implied:.3g} physics steps/s "
          f"({result['overhead_ratio']:.2f} of raw, pairs {min(pair_ratios):.2f}-{max(pair_ratios):.2f}) | PPO {result['ppo_env_steps_per_s']:.3g} env-steps/s "
          f"(collect {result['ppo_collect_s']:.2f} s, of it env steps {result['ppo_collect_env_step_s']:.2f} s; learn {result['ppo_learn_s']:.2f} s) -> {out / stem}.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
