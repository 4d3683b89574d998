"""python -m legged_lab.bench task=NAME [env.num_envs=N] [repeats=7] [bench_steps=40] [out=out/bench]
       [actions=zero,gaussian,policy] [policy=PATH.onnx]

Measures, in one run on one device:
1. raw MuJoCo Warp physics steps/s of the task's scene: the graph-captured ``step`` launches alone,
   timed inside the env's own rollout (same model, worlds, states, contacts and solver settings),
   plus a stand-alone loop of the same graph for reference;
2. the task's env-steps/s and the physics steps/s that implies (env-steps x decimation), with their
   ratio to (1); (1) and (2) alternate in adjacent blocks of ``bench_steps`` env steps of one rollout
   and the ratio is the median of the pairs' ratios (``paired_rates``). Blocks of 40 steps keep a
   pair's two halves in the same contact states; at 100 the pairs of one H100 run spread 0.65-1.40.
   This runs once per action source, each from a fresh reset: ``zero`` (the default pose held),
   ``gaussian`` (actions of std 1, seeded) and ``policy`` (an exported ONNX policy, ``policy=PATH``,
   run in torch on the device by ``legged_lab.io.torch_policy``): the solver's cost follows the motion;
3. env-steps/s of full PPO iterations and their split: the collection into the env's steps, the
   policy's inference and the rollout storage; the update into its minibatches. Spans are timed with
   CUDA events (the host clock on CPU) and read once per iteration, so no sync is added inside.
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
from collections.abc import Callable
from importlib.metadata import version
from pathlib import Path

import torch

from legged_lab.config import ConfigError, parse_overrides
from legged_lab.io.torch_policy import load_torch_policy
from legged_lab.runner import Runner, help_text, load_run_cfg, make_env
from legged_lab.sim.capture import COMPILED_PARTS
from legged_lab.utils.cli_args import check_creatable, number


def sync_device(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


class Spans:
    """Time spent inside a callable, call by call, without a sync until :meth:`seconds` reads it:
    a pair of CUDA events on the current stream per call, the host clock on CPU (where a launch is
    synchronous)."""

    def __init__(self, device: torch.device):
        self.cuda = device.type == "cuda"
        self._spans: list = []

    def mark(self):
        if not self.cuda:
            return time.perf_counter()
        event = torch.cuda.Event(enable_timing=True)
        event.record()
        return event

    def wrap(self, fn: Callable) -> Callable:
        def timed(*args, **kwargs):
            start = self.mark()
            out = fn(*args, **kwargs)
            self._spans.append((start, self.mark()))
            return out
        return timed

    def add(self, start, end) -> None:
        self._spans.append((start, end))

    def seconds(self) -> list[float]:
        """Each call's seconds since the last read (the caller has synchronized the device)."""
        out = [a.elapsed_time(b) / 1e3 if self.cuda else b - a for a, b in self._spans]
        self._spans.clear()
        return out


ACTION_SOURCES = ("zero", "gaussian", "policy")


def action_source(env, name: str, policy_path: str = "") -> Callable[[], torch.Tensor]:
    """``actions()`` -> (num_envs, num_actions) for one source, read from the env's live observation:
    ``zero``, ``gaussian`` (std 1 in action units, seeded) or ``policy`` (the ONNX file ``policy_path``)."""
    shape = (env.num_envs, env.num_actions)
    if name == "zero":
        zeros = torch.zeros(shape, device=env.device)
        return lambda: zeros
    if name == "gaussian":
        generator = torch.Generator(device=env.device).manual_seed(0)
        return lambda: torch.randn(shape, device=env.device, generator=generator)
    if name != "policy":
        raise ConfigError(f"actions: unknown source {name!r}; expected some of {', '.join(ACTION_SOURCES)}")
    if not policy_path:
        raise ConfigError("actions=policy needs policy=PATH.onnx (an exported policy of this task)")
    try:
        policy, metadata = load_torch_policy(policy_path, env.device)
    except ValueError as e:
        raise ConfigError(f"policy: {e}") from None
    obs = env.obs["policy"]
    actions = policy(obs)
    if actions.shape != shape:
        raise ConfigError(f"policy: {policy_path} maps this task's {tuple(obs.shape)} observations to actions of "
                          f"shape {tuple(actions.shape)}, expected {shape} (exported for task "
                          f"{metadata.get('task', '?')!r})")
    return lambda: policy(env.obs["policy"])


def physics_in_env(env, steps: int, repeats: int, actions: Callable[[], torch.Tensor] | None = None) -> list[float]:
    """Physics steps/s of the graph-captured ``mjw.step`` alone, timed inside the env's own rollout.

    The solver's work depends on the contacts, and a loop that holds the last torques lets the
    robots fall, which changes them (on an H100 such a loop can run 2.6 M or 4.2 M steps/s depending on
    where the rollout left the worlds). So each physics launch of the env step is timed by
    itself (CUDA events on the step's stream; the host clock on CPU, where a launch is synchronous):
    the same graph, the same states and contacts the env simulates, resets included."""
    sim = env.sim
    shadowed = vars(sim).get("physics_step")  # someone else's wrapper, put back afterwards
    spans = Spans(env.device)
    actions = actions or action_source(env, "zero")
    rates = []
    sim.physics_step = spans.wrap(sim.physics_step)
    try:
        # A captured step replays its physics inside its own graph(s), out of reach of the events:
        # the rollout goes on uncaptured while it is timed (the physics graph is the same).
        with env.stepping_uncaptured():
            for _ in range(repeats):
                for _ in range(steps):
                    env.step(actions())
                sync_device(env.device)
                seconds = spans.seconds()
                rates.append(len(seconds) * env.num_envs / sum(seconds))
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


def env_steps(env, steps: int, repeats: int, warmup: int = 5,
              actions: Callable[[], torch.Tensor] | None = None) -> list[float]:
    """Env-steps/s of ``env.step`` alone (the actions' own cost left out), per repeat of ``steps``."""
    actions = actions or action_source(env, "zero")
    for _ in range(warmup):
        env.step(actions())
    spans = Spans(env.device)
    step = spans.wrap(env.step)
    rates = []
    for _ in range(repeats):
        for _ in range(steps):
            step(actions())
        sync_device(env.device)
        rates.append(steps * env.num_envs / sum(spans.seconds()))
    return rates


def paired_rates(env, steps: int, repeats: int, warmup: int = 50,
                 actions: Callable[[], torch.Tensor] | None = None) -> tuple[list[float], list[float]]:
    """Env-steps/s and in-env physics steps/s from adjacent blocks of one zero-policy rollout.

    The solver's cost follows the contacts, which drift as the worlds settle and walk, so an env
    block and a physics block far apart in the rollout compare different states (on an H100 three
    env repeats of one run can spread from 465 k to 819 k env-steps/s). Each repeat is ``steps`` env
    steps timed as the product runs them, then the next ``steps`` with each physics launch timed
    (``physics_in_env``); the overhead ratio is taken per pair. Returns ``(env_rates, raw_rates)``,
    one of each per repeat."""
    env_rates, raw_rates = [], []
    env_steps(env, 0, 0, warmup=warmup, actions=actions)  # past the drop onto the ground and the capture
    for _ in range(repeats):
        env_rates += env_steps(env, steps, 1, warmup=0, actions=actions)
        raw_rates += physics_in_env(env, steps, 1, actions=actions)
    return env_rates, raw_rates


def by_action(env, sources: list[str], policy_path: str, steps: int, repeats: int) -> dict[str, dict]:
    """``paired_rates`` under each action source, each from a fresh reset of every world."""
    out = {}
    for name in sources:
        actions = action_source(env, name, policy_path)
        env.reset()
        env_rates, raw_rates = paired_rates(env, steps, repeats, actions=actions)
        pairs = [e * env.decimation / r for e, r in zip(env_rates, raw_rates)]
        raw = statistics.median(raw_rates)
        out[name] = {"env_steps_per_s": statistics.median(env_rates), "raw_physics_steps_per_s": raw,
                     "overhead_ratio": statistics.median(pairs),
                     "physics_ms_per_env_step": 1e3 * env.num_envs * env.decimation / raw,
                     "repeats": {"env_steps_per_s": env_rates, "raw_physics_steps_per_s": raw_rates,
                                 "overhead_ratio": pairs}}
    return out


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
    """Full PPO iterations, each split into the collection (the env's own steps, the policy's
    inference ``alg.act``, the rollout storage ``alg.process_env_step``, and the rest: rsl-rl's
    bookkeeping) and the update (``alg.update``, and in it each minibatch, from one optimizer step
    to the next). Every span is a pair of events read after rsl-rl's own end-of-iteration log."""
    runner = Runner(env, cfg.agent, None, str(env.device), cfg.task)
    alg = runner.alg
    spans = {k: Spans(env.device) for k in ("env", "inference", "storage", "update")}
    minibatch_ends = Spans(env.device)
    update_start = []
    times = []
    log = runner.logger.log
    step_optimizer = alg.optimizer.step

    def update():
        update_start[:] = [minibatch_ends.mark()]
        return spans["update"].wrap(type(alg).update)(alg)

    def optimizer_step(*args, **kwargs):
        out = step_optimizer(*args, **kwargs)
        end = minibatch_ends.mark()
        minibatch_ends.add(update_start[0], end)
        update_start[0] = end
        return out

    def record(*args, **kwargs):
        sync_device(env.device)
        row = {k: sum(v.seconds()) for k, v in spans.items()}
        minibatches = minibatch_ends.seconds()
        times.append({"collect_s": kwargs["collect_time"], "learn_s": kwargs["learn_time"],
                      "collect_env_step_s": row["env"], "collect_inference_s": row["inference"],
                      "collect_storage_s": row["storage"], "update_s": row["update"],
                      "minibatches": len(minibatches),
                      "minibatch_s": statistics.median(minibatches) if minibatches else 0.0})
        log(*args, **kwargs)

    runner.logger.log = record
    env.step = spans["env"].wrap(env.step)
    alg.act = spans["inference"].wrap(alg.act)
    alg.process_env_step = spans["storage"].wrap(alg.process_env_step)
    alg.update = update
    alg.optimizer.step = optimizer_step
    try:
        runner.learn(repeats + 1)
    finally:
        del env.step  # back to the class's step
    collected = cfg.agent.num_steps_per_env * env.num_envs
    return [t | {"env_steps_per_s": collected / (t["collect_s"] + t["learn_s"])} for t in times[1:]]


def action_sources(actions: str, policy_path: str) -> list[str]:
    """The sources to run, ``zero`` always first (the top-level figures are its): ``actions`` as a
    comma list, by default zero and gaussian, and policy too when ``policy_path`` is given."""
    names = [a for a in actions.split(",") if a] or ["zero", "gaussian", *(["policy"] if policy_path else [])]
    unknown = [n for n in names if n not in ACTION_SOURCES]
    if unknown:
        raise ConfigError(f"actions: unknown source(s) {unknown}; expected a comma list of {', '.join(ACTION_SOURCES)}")
    if "policy" in names and not policy_path:
        raise ConfigError("actions=policy needs policy=PATH.onnx (an exported policy of this task)")
    return ["zero", *[n for n in dict.fromkeys(names) if n != "zero"]]


def write_result(result: dict, out: Path, task: str, env) -> None:
    """``bench_TASK_N_DEVICE.json`` and its markdown table under ``out``, and the summary lines."""
    out.mkdir(parents=True, exist_ok=True)
    dev = env.device
    # named after what ran (capture is CUDA-only, and a failed one falls back), not what was asked
    captured = env._step_graph is not None
    stem = (f"bench_{task}_{env.num_envs}_{dev.type}" + ("" if captured else "_eager")
            + ("_split" if captured and env._step_graph.mode == "split" else ""))
    (out / f"{stem}.json").write_text(json.dumps(result, indent=2) + "\n")
    table = "\n".join(f"| {k} | {v:.4g} |" if isinstance(v, float) else f"| {k} | {v} |"
                      for k, v in result.items() if k not in ("repeats", "versions"))
    (out / f"{stem}.md").write_text(f"# {task}, {env.num_envs} envs on {dev}\n\n| metric | value |\n|---|---|\n"
                                    f"{table}\n")
    for name, r in result["env_steps_per_s_by_action"].items():
        print(f"actions={name}: env {r['env_steps_per_s']:.3g} env-steps/s, {r['overhead_ratio']:.2f} of in-env physics "
              f"({r['physics_ms_per_env_step']:.2f} ms physics per env step)")
    pairs = result["repeats"]["overhead_ratio"]
    print(f"raw physics {result['raw_physics_steps_per_s']:.3g} steps/s | env {result['env_steps_per_s']:.3g} env-steps/s "
          f"= {result['env_physics_steps_per_s']:.3g} physics steps/s ({result['overhead_ratio']:.2f} of raw, pairs "
          f"{min(pairs):.2f}-{max(pairs):.2f}) | PPO {result['ppo_env_steps_per_s']:.3g} env-steps/s (collect "
          f"{result['ppo_collect_s']:.2f} s, of it env steps {result['ppo_collect_env_step_s']:.2f} s; learn "
          f"{result['ppo_learn_s']:.2f} s) -> {out / stem}.json")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    bench_keys = {"repeats": 7, "out": "out/bench", "bench_steps": 40, "actions": "", "policy": ""}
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
        sources = action_sources(str(bench_keys["actions"]), str(bench_keys["policy"]))
    except (ConfigError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    try:
        env = make_env(cfg)  # a task's command checks its files and settings here
        for name in sources:  # a policy that does not fit the task fails before the timing
            action_source(env, name, str(bench_keys["policy"]))
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    dev = env.device
    rates_by_action = by_action(env, sources, str(bench_keys["policy"]), steps, repeats)
    zero = rates_by_action["zero"]["repeats"]
    env_rates, raw_rates, pair_ratios = zero["env_steps_per_s"], zero["raw_physics_steps_per_s"], zero["overhead_ratio"]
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
        "env_steps_per_s_by_action": {k: {kk: vv for kk, vv in v.items() if kk != "repeats"}
                                      for k, v in rates_by_action.items()},
        "policy": str(bench_keys["policy"]),
        "ppo_env_steps_per_s": statistics.median(p["env_steps_per_s"] for p in ppo),
        "ppo_collect_s": statistics.median(p["collect_s"] for p in ppo),
        "ppo_learn_s": statistics.median(p["learn_s"] for p in ppo),
        "ppo_update_s": statistics.median(p["update_s"] for p in ppo),
        "ppo_update_minibatch_s": statistics.median(p["minibatch_s"] for p in ppo),
        "ppo_update_minibatches": ppo[0]["minibatches"],
        "ppo_collect_inference_s": statistics.median(p["collect_inference_s"] for p in ppo),
        "ppo_collect_storage_s": statistics.median(p["collect_storage_s"] for p in ppo),
        # the env's steps inside the collection, under the policy's actions (not the zero policy's)
        "ppo_collect_env_step_s": statistics.median(p["collect_env_step_s"] for p in ppo),
        "ppo_env_ms_per_env_step": 1e3 * statistics.median(p["collect_env_step_s"] for p in ppo)
        / cfg.agent.num_steps_per_env,
        "repeats": {"raw_physics_steps_per_s": raw_rates, "raw_physics_standalone_steps_per_s": standalone_rates,
                    "env_steps_per_s": env_rates, "overhead_ratio": pair_ratios, "ppo": ppo,
                    "by_action": {k: v["repeats"] for k, v in rates_by_action.items()}, "torch_graphs_ms_per_env_step": graph_ms},
        "versions": {p: version(p) for p in ("torch", "mujoco", "mujoco-warp", "warp-lang", "rsl-rl-lib")},
        "command": "python -m legged_lab.bench " + " ".join(argv),
    }
    write_result(result, Path(str(bench_keys["out"])), cfg.task, env)
    return 0


if __name__ == "__main__":
    sys.exit(main())
