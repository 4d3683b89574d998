"""Training checkpoints: find a run's latest, check a file before anything is built, load one
into a runner, and the trained policy of one as a function of the observations."""

from __future__ import annotations

import functools
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import torch

from legged_lab.config import ConfigError
from legged_lab.utils.torch_file import READ_ERRORS, first_line, load_torch_file

if TYPE_CHECKING:
    from legged_lab.envs.env import LeggedEnv
    from legged_lab.runner.ppo import Runner
    from legged_lab.runner.run_setup import RunCfg


def latest_checkpoint(path: str, key: str) -> str:
    """``path`` itself, or for a run folder (``logs/TASK/DATE_RUN``) its ``model_N.pt`` with the
    largest N, as legged_gym's ``load_run`` picks the last checkpoint of a run. One that is not a
    usable checkpoint (cut short by a killed save, non-finite weights) is skipped with a warning
    naming it, for the next largest N."""
    folder = Path(path)
    if not folder.is_dir():
        return path
    numbered = []
    for candidate in folder.glob("model_*.pt"):
        suffix = candidate.stem.removeprefix("model_")
        if suffix.isdigit():
            numbered.append((int(suffix), candidate))
    if not numbered:
        raise ConfigError(f"{key}: the folder {path!r} holds no model_N.pt (expected a run folder of "
                          f"legged_lab.train, or a checkpoint file)")
    skipped = []
    for _, candidate in sorted(numbered, reverse=True):
        try:
            check_checkpoint_file(str(candidate), key)
        except ConfigError as e:
            skipped.append(str(e))
            print(f"warning: {key}: skipping {candidate.name} of the run folder {path}, it is not usable: {e}",
                  file=sys.stderr)
            continue
        return str(candidate)
    raise ConfigError(f"{key}: no checkpoint of the folder {path!r} can be used; the last one: {skipped[0]}")


def check_checkpoint_file(path: str, key: str) -> None:
    """Refuses a missing file or one that is not a saved training state, before any env or runner is built.

    Read here rather than first at ``runner.load`` so that a wrong path stops the run before the
    runner prints its model summary and before train writes a log folder. Whether the networks'
    sizes fit the task is checked by :func:`check_checkpoint_fits` and :func:`load_checkpoint`.
    """
    if not Path(path).is_file():
        raise ConfigError(f"{key}: checkpoint file {path!r} not found")
    stat = os.stat(path)
    _checkpoint_facts(path, key, stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=8)
def _checkpoint_facts(path: str, key: str, mtime_ns: int, size: int) -> tuple[tuple[int, int] | None, str | None]:
    """(actor input and output widths, or None where neither the saved infos nor an rsl-rl MLP
    give them; the task it was trained on, or None) of a training checkpoint, or the ``ConfigError``
    for one that is not. Keyed on the file's time and size, so that the config check and
    :func:`check_checkpoint_fits` read it once."""
    state = load_torch_file(path, "a training checkpoint (a model_N.pt written by legged_lab.train)", key, ConfigError)
    if not isinstance(state, dict) or "iter" not in state:
        found = sorted(state)[:6] if isinstance(state, dict) else type(state).__name__
        raise ConfigError(f"{key}: {path!r} is not a training checkpoint (expected a dict with the models' "
                          f"state dicts and 'iter', as legged_lab.train writes; found {found})")
    if (bad := _nonfinite_weight(state)) is not None:
        raise ConfigError(f"{key}: {path!r} holds non-finite weights (NaN or inf) in {bad}; nothing can be trained "
                          f"on or run from them (the run that saved it diverged: take an earlier model_N.pt)")
    infos = state.get("infos") if isinstance(state.get("infos"), dict) else {}
    if isinstance(infos.get("policy_obs_dim"), int) and isinstance(infos.get("num_actions"), int):
        return (infos["policy_obs_dim"], infos["num_actions"]), infos.get("task")
    # Checkpoints from before the sizes were saved: the first and last linear layer of rsl-rl's actor MLP.
    actor = state.get("actor_state_dict", {})
    layers = [v for k, v in actor.items() if k.startswith("mlp.") and k.endswith(".weight") and v.dim() == 2]
    widths = (int(layers[0].shape[1]), int(layers[-1].shape[0])) if layers else None
    return widths, infos.get("task")


def _nonfinite_weight(state: dict) -> str | None:
    """``"MODEL['NAME']"`` of the first network tensor of a checkpoint with a NaN or inf, or None."""
    for model, tensors in state.items():
        if not (model.endswith("_state_dict") and model != "optimizer_state_dict" and isinstance(tensors, dict)):
            continue
        for name, value in tensors.items():
            if isinstance(value, torch.Tensor) and value.is_floating_point() and not bool(value.isfinite().all()):
                return f"{model}[{name!r}]"
    return None


def check_checkpoint_fits(path: str, env: LeggedEnv, task: str, key: str) -> None:
    """Compares the actor's input and output widths saved in ``path`` with ``env``'s observation and
    action sizes before a runner is built, so that a checkpoint of another task is refused in one
    line (rsl-rl would print its model summary first). Checkpoints whose widths it cannot find
    pass on to :func:`load_checkpoint`, which checks every tensor."""
    stat = os.stat(path)
    saved, trained_on = _checkpoint_facts(path, key, stat.st_mtime_ns, stat.st_size)
    wanted = (env.observations.group_dim("policy"), env.num_actions)
    if saved is not None and saved != wanted:
        origin = f" on task {trained_on!r}" if trained_on else ""
        raise ConfigError(f"{key}: {path!r} was trained{origin} with {saved[0]} observations and {saved[1]} "
                          f"actions; task {task!r} has {wanted[0]} and {wanted[1]}")


def load_checkpoint(runner: Runner, path: str, device: str, key: str, actor_only: bool = False) -> None:
    """``runner.load`` with a clear error when the file is not a checkpoint of this task.

    ``actor_only``: load the policy alone (play and evaluation). The critic's privileged observations
    may change after a policy was trained; that must not stop the policy from running."""
    # A missing or foreign file is named as such here too: library callers (evaluation scripts) reach
    # this without the CLI's earlier check, and torch's load error would read as a size mismatch.
    check_checkpoint_file(path, key)
    try:
        infos = runner.load(path, load_cfg={"actor": True} if actor_only else None, map_location=device)
    except READ_ERRORS as e:  # torch's own messages are deep
        raise ConfigError(f"{key}: {path!r} is not a checkpoint of task {runner.task!r} with these "
                          f"observation/action sizes ({runner.legged_env.observations.group_dim('policy')} obs, "
                          f"{runner.legged_env.num_actions} actions): {first_line(e)}") from None
    trained_on = (infos or {}).get("task") if isinstance(infos, dict) else None
    if trained_on is not None and trained_on != runner.task:
        # The sizes fit, so this may be meant (a sim-to-sim check, a warm start); say it rather than refuse.
        print(f"warning: {key}: {path} was trained on task {trained_on!r}; running it in task {runner.task!r}",
              file=sys.stderr)


def load_policy(env: LeggedEnv, cfg: RunCfg, path: str, key: str = "checkpoint"):
    """The trained policy in ``path`` (actor only) as a function of the observations, for play and
    evaluation. Building the runner draws the initial weights of both networks from torch's random
    stream, so the stream is reseeded with ``cfg.seed`` afterwards: a rollout's random draws (resets,
    commands, observation noise) then depend on the seed alone, not on the networks' sizes (one more
    critic input would change every rollout otherwise)."""
    from legged_lab.runner.ppo import Runner

    runner = Runner(env, cfg.agent, None, str(env.device), cfg.task)
    load_checkpoint(runner, path, str(env.device), key, actor_only=True)
    policy = runner.get_inference_policy(str(env.device))
    torch.manual_seed(cfg.seed)
    return policy
