"""Graph capture and compilation of the env step, for the GPU.

The env hands over a step made of parts that work on its own buffers (``_pre_physics``,
``_actuator_substep``, ``_post_physics`` and ``_step_body``, the parts in order with the physics).
Here they are compiled with torch.compile (:func:`compile_parts`) and recorded as CUDA graphs
(:func:`capture_step`, :class:`StepGraph`) that replay the step in one or a few launches. The env
keeps the state this needs: ``_step_graph`` (None while eager), ``_graph_attrs`` and ``_hold_graph``.
"""

from __future__ import annotations

import contextlib
import logging

import torch
import warp as wp

# The pure-torch parts of the step that ``compile_parts`` fuses with torch.compile, one graph each.
COMPILED_PARTS = ("_pre_physics", "_actuator_substep", "_evaluate_step", "_reset_state", "_prepare_next_step")
# Eager steps before the step is captured: kernels compile and the allocator warms up first.
CAPTURE_AFTER_STEPS = 3

log = logging.getLogger(__name__)


def state_tensors(env) -> dict[str, torch.Tensor]:
    """{"name" or "owner.name": tensor} over the env and the objects that keep its state."""
    found = {}
    owners = {"": env, "command.": env.command, "actuator.": env.actuator, "actuator.delay.": env.actuator.delay,
              "rewards.": env.rewards, "terminations.": env.terminations, "events.": env.events}
    for prefix, owner in owners.items():
        for k, v in vars(owner).items():
            if isinstance(v, torch.Tensor):
                found[prefix + k] = v
            elif isinstance(v, dict):
                found.update({f"{prefix}{k}[{kk}]": vv for kk, vv in v.items() if isinstance(vv, torch.Tensor)})
    found.pop("terminations.term_dones", None)
    return {k: v for k, v in found.items() if not k.startswith("terminations.term_dones[")}


def compiled_or_eager(fn):
    """``torch.compile(fn)`` that falls back to ``fn`` for good if its first call fails to compile
    (a missing compiler or an unsupported op must cost speed, not the run). Compilation happens
    before anything runs, so the eager retry does not repeat side effects. ``fullgraph``: a graph
    break is such a failure too, since the pieces around it would be specialized per call site's
    constants and, past Dynamo's recompile limit, run slower than eager."""
    compiled = torch.compile(fn, dynamic=False, fullgraph=True)
    chosen = [compiled]

    def call():
        if chosen[0] is compiled and not getattr(call, "ok", False):
            try:
                result = compiled()
                call.ok = True
                return result
            except Exception as e:  # noqa: BLE001 (any compiler failure)
                log.warning("torch.compile of %s failed (%s: %s); it runs unfused", fn.__name__, type(e).__name__, e)
                chosen[0] = fn
        return chosen[0]()

    return call


def compile_parts(env) -> None:
    """Fuse the pure-torch parts of the step (the actuator law, the terms) into few kernels with
    ``torch.compile``; in a captured step each unfused op would cost a kernel of its own."""
    if env.device.type == "cuda":
        try:
            import triton  # noqa: F401  (Inductor's GPU backend)
        except ImportError:
            log.info("triton is not installed; the step's terms run unfused")
            return
    for name in COMPILED_PARTS:
        setattr(env, name, compiled_or_eager(getattr(env, name)))


class StepGraph:
    """The env step as CUDA graphs, in one of two layouts (``EnvCfg.capture_mode``):

    - "whole": one graph holds the step: the torch work and MuJoCo Warp's kernels, its solver loop
      a conditional node. torch begins the capture and registers it with Warp as external, so Warp
      builds its conditional nodes into torch's graph; one launch per step.
    - "split": ``pre``, ``decimation`` x (``actuator``, Warp's physics graph), ``post``; three torch
      graphs replayed around the physics graph, ``2 + 2 * decimation`` launches per step.

    With ``record=False`` (CPU, where torch cannot be captured) the parts are kept as the functions
    themselves, so that the replayed step's control flow runs and is tested without a GPU.
    """

    def __init__(self, env, record: bool = True, mode: str = "whole"):
        self.env, self.mode = env, mode
        self._warp_capture = None
        split_parts = (env._pre_physics, env._actuator_substep, env._post_physics)
        if not record:
            self.graphs = [Replayable(fn) for fn in ((env._step_body,) if mode == "whole" else split_parts)]
            return
        stream = torch.cuda.current_stream(env.device)  # Warp's stream (see Simulation)
        pool = torch.cuda.graph_pool_handle()
        if mode == "whole":
            try:
                self.graphs = [self._capture_whole(stream, pool)]
                return
            except Exception as e:  # noqa: BLE001 (a driver or library that cannot nest the captures)
                log.warning("capturing the whole step as one CUDA graph failed (%s: %s); capturing it split around "
                            "the physics graph", type(e).__name__, e)
                torch.cuda.synchronize(env.device)
                self.mode = "split"
                pool = torch.cuda.graph_pool_handle()
        self.graphs = []
        for fn in split_parts:
            graph = torch.cuda.CUDAGraph()
            # Warp launches inside (the masked reset_data, set_const) join the capture on this stream.
            with torch.cuda.graph(graph, pool=pool, stream=stream, capture_error_mode="thread_local"):
                fn()
            self.graphs.append(graph)

    def _capture_whole(self, stream, pool) -> torch.cuda.CUDAGraph:
        env, sim = self.env, self.env.sim
        graph = torch.cuda.CUDAGraph()
        device_index = env.device.index or 0
        # Warp pauses and resumes the capture around each conditional node (the solver loop). torch's
        # allocator sends a capture's tensors to the graph's pool by the stream's capture id; should a
        # resumed capture carry a new id, the torch work after the physics would allocate outside any
        # pool, in memory that others may reuse between replays. So this thread's allocations are
        # routed as well, to a side pool of their own: torch (2.11) refuses a second routing to the
        # graph's pool ("already recording to mempool_id"), and it tries the
        # capture-id route first, so the side pool only takes what that route would miss. Nothing
        # frees the side pool, so its blocks stay the graph's for the env's life.
        route = getattr(torch._C, "_cuda_beginAllocateCurrentThreadToPool", None)
        self._side_pool = torch.cuda.graph_pool_handle() if route is not None else None
        with torch.cuda.graph(graph, pool=pool, stream=stream, capture_error_mode="thread_local"):
            if route is not None:
                try:
                    route(device_index, self._side_pool)
                except RuntimeError as e:
                    log.warning("routing the capture thread's allocations failed (%s); relying on the capture id", e)
                    route = None
            wp.capture_begin(stream=sim.wp_stream, external=True, force_module_load=False)
            try:
                with sim.stepping_kernels():
                    env._step_body()
            finally:
                # Holds the Warp resources the capture allocated (solver scratch, module references).
                self._warp_capture = wp.capture_end(stream=sim.wp_stream)
                if route is not None:
                    torch._C._cuda_endAllocateToPool(device_index, self._side_pool)
        return graph

    def replay(self) -> None:
        if self.mode == "whole":
            self.graphs[0].replay()
            return
        pre, actuator, post = self.graphs
        pre.replay()
        for _ in range(self.env.decimation):
            actuator.replay()
            self.env.sim.physics_step()
        post.replay()


class Replayable:
    """A part kept as the function itself, replayed by calling it (CPU)."""

    def __init__(self, fn):
        self.replay = fn


def capture_step(env, derived_state: tuple[str, ...]) -> StepGraph | None:
    """Record ``env``'s step as CUDA graphs (:class:`StepGraph`, in ``cfg.capture_mode``); None (eager)
    if that fails. Either way a step costs no host work that grows with the terms.

    ``derived_state``: the attributes the step rebinds to fresh tensors every time (the env's
    ``_DERIVED_STATE``); the graph's are kept so that :func:`restore_graph_attrs` can point readers
    back at them after eager work."""
    before = state_tensors(env)
    try:
        step = StepGraph(env, record=env._capture_record, mode=env.cfg.capture_mode)
    except Exception as e:  # keep training (slower) rather than die on a driver/runtime quirk
        log.warning("CUDA graph capture of the env step failed (%s: %s); stepping eagerly", type(e).__name__, e)
        if env.device.type == "cuda":
            torch.cuda.synchronize(env.device)
        return None
    reassigned = sorted(k for k, v in state_tensors(env).items()
                        if k in before and before[k] is not v and k.split(".")[-1] not in env._derived_names())
    if reassigned:
        log.warning("the step reassigns state tensors %s instead of updating them in place, so a captured "
                    "step would not carry them over; stepping eagerly (write them with copy_ or [:] =)",
                    reassigned)
        return None
    env._graph_attrs = {k: getattr(env, k) for k in derived_state}
    return step

@contextlib.contextmanager
def stepping_uncaptured(env):
    """Step with the torch work issued op by op and each physics step launched on its own, even
    once the step is captured (the bench times the physics launches inside the env's rollout
    this way); the captured step resumes afterwards from the state reached."""
    env._hold_graph = True
    try:
        yield
    finally:
        env._hold_graph = False
        with torch.inference_mode():
            restore_graph_attrs(env)


def restore_graph_attrs(env) -> None:
    """After eager work on a captured env, point the derived-state names back at the graph's
    tensors (holding the eager values) so that readers see what each replay writes."""
    if env._step_graph is None:
        return
    for name, tensor in env._graph_attrs.items():
        value = getattr(env, name)
        if value is not tensor:
            tensor.copy_(value)
            setattr(env, name, tensor)
