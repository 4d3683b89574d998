"""The env step can be replayed as CUDA graphs: it keeps all cross-step state in place.

A captured step reads and writes the tensors it saw at capture; a step that rebinds a state
attribute to a new tensor would, once captured, keep reading the old one. The CPU test checks
that invariant for every registered task; the CUDA test checks that replay equals eager stepping.
"""

import shutil

import pytest
import torch

from legged_lab import registry
from legged_lab.envs.env import _DERIVED_STATE, LeggedEnv
from legged_lab.sim.capture import COMPILED_PARTS, compile_parts
from legged_lab.sim.capture import state_tensors as _tensor_attributes

CUDA_EQUIVALENCE_TASKS = ("velocity-go1", "mimoc-go1", "jump-go1")
"""Tasks whose captured step the CUDA test compares with the eager one: their step draws no random
numbers between resets, so the graph's random stream (not eager's) changes nothing else."""


def _env(task: str, num_envs: int, device: str, capture: bool = True, commands: dict | None = None) -> LeggedEnv:
    cfg = registry.get(task).env_cfg()
    cfg.num_envs = num_envs
    for key, value in (commands or {}).items():
        setattr(cfg.commands, key, value)
    cfg.capture_step = cfg.compile_step = capture
    return LeggedEnv(cfg, device=device, seed=3)


def _trace_compiled_parts(env: LeggedEnv, backend: str = "eager") -> None:
    """Hand the parts ``compile_step`` compiles to torch.compile with a backend that needs no compiler:
    "eager" is Dynamo's tracing alone; "aot_eager" adds AOTAutograd's functionalization, where an
    augmented assignment to an attribute (``self.timer -= dt``) comes back as a new tensor although
    plain Python updates it in place (Inductor, used on the GPU, functionalizes the same way)."""
    torch._dynamo.reset()
    for name in COMPILED_PARTS:
        setattr(env, name, torch.compile(getattr(env, name), backend=backend, fullgraph=True, dynamic=False))


# latent-style-go1 once more with its data starts' history path, which writes the style window at resets
IN_PLACE_CASES = [(t, None) for t in registry.names() if t.endswith("go1")] + [
    ("latent-style-go1", {"start_from_data": 1.0, "start_with_history": True})]


@pytest.mark.parametrize("traced", [False, True], ids=["eager", "compiled"])
@pytest.mark.parametrize("task,commands", IN_PLACE_CASES, ids=[t + ("-history" if c else "") for t, c in IN_PLACE_CASES])
def test_step_keeps_state_tensors_in_place(task, commands, traced):
    """On the GPU the step is compiled and then captured; a rebound tensor makes the env step
    eagerly for the whole run (an augmented assignment such as ``command.next_draw -= dt`` does so
    under torch.compile, which the "compiled" case traces)."""
    env = _env(task, 4, "cpu", commands=commands)
    if traced:
        _trace_compiled_parts(env, "aot_eager")
    actions = torch.zeros(env.num_envs, env.num_actions)
    env.step(actions)
    before = _tensor_attributes(env)
    # Force resets in half the worlds so the reset path runs too.
    env.episode_length_buf = torch.tensor([env.max_episode_length] * 2 + [0] * 2)
    for _ in range(3):
        env.step(0.3 * torch.randn(env.num_envs, env.num_actions))
    derived = env._derived_names()
    rebound = sorted(k for k, v in _tensor_attributes(env).items()
                     if k in before and v is not before[k] and k.split(".")[-1] not in derived)
    assert rebound == [], f"{task}: the step rebinds state tensors {rebound}; update them in place"
    torch._dynamo.reset()


@pytest.mark.parametrize("task", [t for t in registry.names() if t.endswith("go1")])
def test_compiled_parts_trace_as_one_graph_each(task):
    """Each part that ``compile_step`` hands to torch.compile traces whole (no graph break) and once
    (no recompile), resets included. A graph break (there, an ``.item()``) inside a helper called with
    several field names splits the part into resumed pieces, which Dynamo then specializes per name;
    which runs slower than eager and can make a compiled GPU bench time out. Dynamo's own tracer
    (the "eager" backend) is enough to see it, and needs no compiler."""
    env = _env(task, 4, "cpu", capture=False)
    _trace_compiled_parts(env)
    with torch._dynamo.config.patch(error_on_recompile=True):
        env.step(torch.zeros(env.num_envs, env.num_actions))
        env.episode_length_buf = torch.tensor([env.max_episode_length] * 2 + [0] * 2)
        for _ in range(3):
            env.step(0.3 * torch.randn(env.num_envs, env.num_actions))
    torch._dynamo.reset()


class _HostTensorCreations(torch.utils._python_dispatch.TorchDispatchMode):
    """Records the ops that turn Python data into a tensor: on CUDA each one is a host-to-device
    copy, which a CUDA graph capture refuses (the env would then step eagerly)."""

    def __init__(self):
        super().__init__()
        self.found = []

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        if func.overloadpacket in (torch.ops.aten.lift_fresh, torch.ops.aten.lift_fresh_copy):
            import traceback

            self.found.append("".join(traceback.format_stack(limit=4)[:-1]))
        return func(*args, **(kwargs or {}))


@pytest.mark.parametrize("task", [t for t in registry.names() if t.endswith("go1")])
def test_step_creates_no_tensors_from_host_data(task):
    env = _env(task, 4, "cpu")
    actions = torch.zeros(env.num_envs, env.num_actions)
    env.step(actions)
    env.episode_length_buf = torch.tensor([env.max_episode_length] * 2 + [0] * 2)  # the reset path too
    mode = _HostTensorCreations()
    with torch.inference_mode(), mode:
        env._step_body()
    assert mode.found == [], f"{task}: the step makes tensors from host data:\n" + "\n".join(mode.found)


def test_feet_timers_accumulate_across_steps():
    env = _env("velocity-go1", 2, "cpu")
    env.sim.qpos[:, env.base_qpos_adr + 2] += 0.3  # start in the air: every foot's air time grows
    actions = torch.zeros(2, env.num_actions)
    env.step(actions)
    first = env.feet_air_time.clone()
    env.step(actions)
    assert torch.all(env.feet_air_time >= first) and torch.all(env.feet_air_time[first > 0] > first[first > 0])


@pytest.mark.parametrize("task,mode", [("velocity-go1", "split")] + [(t, "whole") for t in CUDA_EQUIVALENCE_TASKS])
def test_replayed_step_is_the_eager_step_on_cpu(task, mode):
    """The captured step's control flow (when capture happens, one step per call, the parts in
    order, derived state pointed back after an eager reset), with the parts replayed as functions."""
    replayed, eager = _env(task, 6, "cpu"), _env(task, 6, "cpu")
    replayed.cfg.capture_mode = mode
    replayed._capture_wanted, replayed._capture_record = True, False
    torch.manual_seed(0)
    actions = [0.3 * torch.randn(6, replayed.num_actions) for _ in range(12)]
    for i, a in enumerate(actions):
        if i == 6:
            replayed.episode_length_buf = torch.tensor([replayed.max_episode_length] * 3 + [0] * 3)
            eager.episode_length_buf = torch.tensor([eager.max_episode_length] * 3 + [0] * 3)
        if i == 9:
            for env in (replayed, eager):
                torch.manual_seed(50)
                env.reset()
        torch.manual_seed(100 + i)  # resets draw random start states: same draws in both
        out_r = replayed.step(a)
        torch.manual_seed(100 + i)
        out_e = eager.step(a)
        assert torch.equal(out_r[0]["policy"], out_e[0]["policy"]), f"step {i}"
        assert torch.equal(out_r[1], out_e[1]) and torch.equal(out_r[2], out_e[2])
    assert replayed._step_graph is not None and replayed._step_graph.mode == mode
    assert len(replayed._step_graph.graphs) == (1 if mode == "whole" else 3)
    assert torch.equal(replayed.episode_length_buf, eager.episode_length_buf)
    assert torch.equal(replayed.sim.qpos, eager.sim.qpos)
    assert torch.equal(replayed.base_lin_vel_b, eager.base_lin_vel_b)


def _sim_arrays(data, prefix=""):
    """{"name": wp.array} over every array of a MuJoCo Warp Data, nested structs included."""
    import dataclasses

    import warp as wp

    found = {}
    for field in dataclasses.fields(data):
        value = getattr(data, field.name)
        if isinstance(value, wp.array):
            found[prefix + field.name] = value
        elif dataclasses.is_dataclass(value):
            found.update(_sim_arrays(value, f"{prefix}{field.name}."))
    return found


def _copy_state(dst: LeggedEnv, src: LeggedEnv) -> None:
    """Make ``dst`` hold exactly ``src``'s state (env tensors and all of MuJoCo Warp's Data), in place,
    so that one step of each can be compared without the chaos of contacts amplifying rounding."""
    import warp as wp

    src_arrays = _sim_arrays(src.sim.data)
    for name, array in _sim_arrays(dst.sim.data).items():
        wp.copy(array, src_arrays[name])
    src_tensors = _tensor_attributes(src)
    with torch.inference_mode():
        for name, tensor in _tensor_attributes(dst).items():
            # _graph_attrs[...] exist only once captured; they alias the attributes copied here.
            if name in src_tensors and 0 not in tensor.stride():  # broadcast views are constants (one element seen many times)
                tensor.copy_(src_tensors[name])


@pytest.mark.parametrize("task", CUDA_EQUIVALENCE_TASKS)
def test_copied_state_steps_the_same_on_cpu(task):
    """The CUDA test's premise, on the CPU: two envs holding the same state step to the same result."""
    a, b = _env(task, 4, "cpu", capture=False), _env(task, 4, "cpu", capture=False)
    for env in (a, b):
        for group in env.cfg.observations.values():
            group.noise = False
    torch.manual_seed(1)
    for _ in range(3):
        a.step(0.3 * torch.randn(4, a.num_actions))  # a drifts away from b's start
    _copy_state(b, a)
    for _ in range(2):
        actions = 0.3 * torch.randn(4, a.num_actions)
        out_a, out_b = a.step(actions), b.step(actions)
        assert torch.equal(a.sim.qpos, b.sim.qpos)
        assert out_a[0].keys() == out_b[0].keys()
        assert all(torch.equal(out_a[0][k], out_b[0][k]) for k in out_a[0]) and torch.equal(out_a[1], out_b[1])


@pytest.mark.skipif(shutil.which("c++") is None and shutil.which("g++") is None,
                    reason="Inductor's CPU backend needs a C++ compiler")
def test_compiled_step_matches_eager_step_on_cpu():
    """The step's pure-torch parts fused by torch.compile (Inductor's C++ backend here, Triton on the
    GPU) step like the eager ones from the same state, resets included, and every part compiled
    (a part that fell back to eager would make this comparison empty)."""
    n = 8
    compiled, eager = _env("velocity-go1", n, "cpu", capture=False), _env("velocity-go1", n, "cpu", capture=False)
    for env in (compiled, eager):
        for group in env.cfg.observations.values():
            group.noise = False
    compile_parts(compiled)
    parts = COMPILED_PARTS
    torch.manual_seed(0)
    reset_step, resetting = 3, torch.arange(n) < n // 2
    for i in range(6):
        _copy_state(compiled, eager)
        if i == reset_step:
            for env in (compiled, eager):
                env.episode_length_buf = torch.where(resetting, env.max_episode_length, 0)
        actions = 0.3 * torch.randn(n, compiled.num_actions)
        obs_c, rew_c, done_c, _ = compiled.step(actions)
        obs_e, rew_e, done_e, _ = eager.step(actions)
        # reset worlds draw their start states from Inductor's random stream, not eager's
        keep = ~resetting if i == reset_step else torch.ones(n, dtype=torch.bool)
        for name, c, e in (("critic obs", obs_c["critic"], obs_e["critic"]), ("reward", rew_c, rew_e),
                           ("qpos", compiled.sim.qpos, eager.sim.qpos),
                           ("feet_air_time", compiled.feet_air_time, eager.feet_air_time)):
            assert torch.allclose(c[keep], e[keep], atol=1e-5, rtol=1e-5), f"step {i}: {name} differs"
        assert torch.equal(done_c, done_e) and torch.equal(compiled.episode_length_buf, eager.episode_length_buf)
        assert torch.equal(compiled.actions[resetting], eager.actions[resetting]), f"step {i}: reset actions"
    assert [p for p in parts if not getattr(getattr(compiled, p), "ok", False)] == []


def test_uncaptured_stepping_pauses_the_graph_and_resumes_it():
    env = _env("velocity-go1", 2, "cpu")
    env._capture_wanted, env._capture_record = True, False
    actions = torch.zeros(2, env.num_actions)
    for _ in range(5):
        env.step(actions)
    replays = []
    graph = env._step_graph
    graph.replay = lambda: (replays.append(1), type(graph).replay(graph))[1]
    with env.stepping_uncaptured():
        env.step(actions)
    assert replays == [] and not env._hold_graph
    # readers see the graph's tensors again (a replay writes those), holding the uncaptured step's values
    assert all(getattr(env, name) is tensor for name, tensor in env._graph_attrs.items())
    env.step(actions)
    assert replays == [1]


@pytest.mark.cuda
@pytest.mark.parametrize("task,mode,compile_step",
                         [("velocity-go1", "split", True), ("velocity-go1", "whole", False)]
                         + [(task, "whole", True) for task in CUDA_EQUIVALENCE_TASKS],
                         ids=lambda v: v if isinstance(v, str) else ("compiled" if v else "uncompiled"))
def test_captured_step_matches_eager_step(task, mode, compile_step):
    """Each step of the captured env, started from the eager env's exact state, gives the eager
    step's result: before the capture (steps 0-2), at it (3) and replayed (4-), with resets in
    some worlds on one step. Reset worlds draw new random start states (the graph's random stream
    is not eager's), so there only the reset itself is compared."""
    n = 64
    envs = []
    for capture in (True, False):
        cfg = registry.get(task).env_cfg()
        cfg.num_envs = n
        cfg.capture_step, cfg.compile_step = capture, capture and compile_step
        cfg.capture_mode = mode
        for group in cfg.observations.values():
            group.noise = False
        envs.append(LeggedEnv(cfg, device="cuda", seed=3))
    captured, eager = envs
    torch.manual_seed(0)
    reset_step, resetting = 6, torch.arange(n, device="cuda") < n // 4
    # Fused kernels round differently, and contacts come in a different order run to run on the GPU:
    # a wrong or stale buffer shows up as errors of order 0.1, far above these.
    tol = {"atol": 1e-3, "rtol": 1e-3} if compile_step else {"atol": 1e-4, "rtol": 1e-4}
    for i in range(10):
        _copy_state(captured, eager)
        if i == reset_step:
            for env in envs:
                env.episode_length_buf = torch.where(resetting, env.max_episode_length, 0)
        actions = 0.3 * torch.randn(n, captured.num_actions, device="cuda")
        obs_c, rew_c, done_c, extras_c = captured.step(actions)
        obs_e, rew_e, done_e, extras_e = eager.step(actions)
        keep = ~resetting if i == reset_step else torch.ones(n, dtype=torch.bool, device="cuda")
        compared = [(f"{group} obs", obs_c[group], obs_e[group]) for group in obs_c]
        for name, c, e in compared + [("reward", rew_c, rew_e), ("qpos", captured.sim.qpos, eager.sim.qpos),
                                      ("feet_air_time", captured.feet_air_time, eager.feet_air_time)]:
            err = (c[keep] - e[keep]).abs().max().item()
            assert torch.allclose(c[keep], e[keep], **tol), f"step {i}: {name} differs by up to {err:.3g}"
        assert torch.equal(done_c, done_e), f"step {i}: dones differ"
        assert torch.equal(captured.episode_length_buf, eager.episode_length_buf), f"step {i}: episode lengths"
        assert (captured._step_graph is not None) == (i >= 3), f"step {i}: capture should happen on the 4th step"
        assert all(torch.isfinite(v).all() for v in obs_c.values())
    assert eager._step_graph is None
    assert captured._step_graph.mode == mode, "the capture fell back to another layout"
    # Outputs are copies: the next step does not change what was handed out.
    kept = obs_c["policy"].clone()
    captured.step(actions)
    assert torch.equal(kept, obs_c["policy"])
    for name in _DERIVED_STATE:
        assert getattr(captured, name).device.type == "cuda"


def test_episode_logs_are_the_means_over_ended_episodes():
    """The batched episode reduction: the logged episode length and reward means are those of the
    episodes that ended, computed here one world at a time."""
    env = _env("velocity-go1", 6, "cpu", capture=False)
    actions = torch.zeros(env.num_envs, env.num_actions)
    for _ in range(4):
        env.step(actions)
    env.episode_length_buf = torch.tensor([env.max_episode_length] * 2 + [3] * 4)  # worlds 0, 1 end next step
    env._episode_stats.zero_()
    sums_before = {k: v.clone() for k, v in env.rewards.episode_sums.items()}
    with torch.inference_mode():
        env._pre_physics()
        for _ in range(env.decimation):
            env._actuator_substep()
            env.sim.physics_step()
        env._evaluate_step()
        ended = env.done_buf.clone()
        sums = {k: v.clone() for k, v in env.rewards.episode_sums.items()}
        lengths = env.episode_length_buf.clone()
        logs = env._logs()
    assert ended.tolist() == [True, True, False, False, False, False]
    assert torch.isclose(logs["Episode_Reward/length_s"], lengths[ended].float().mean() * env.dt)
    for k in sums_before:
        expected = sums[k][ended].mean() / env.cfg.episode_length_s
        assert torch.isclose(logs[f"Episode_Reward/{k}"], expected, atol=1e-7), k
    assert torch.isclose(logs["Episode_Termination/time_out"], torch.tensor(1.0))
