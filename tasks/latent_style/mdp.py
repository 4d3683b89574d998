"""Terms of latent-style locomotion; they read the task state kept by ``LatentStyleCommand``."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

if TYPE_CHECKING:
    from legged_lab.envs.env import LeggedEnv


def style_code(env: LeggedEnv) -> torch.Tensor:
    """(num_envs, n_codes * n_classes) the commanded style code, one-hot per slot (observation)."""
    return env.command.style.flatten(1)


def own_style_probs(env: LeggedEnv) -> torch.Tensor:
    """(num_envs, n_codes * n_classes) the encoder's class probabilities of the window the style
    reward scored in the step just taken (privileged critic observation; see ``scored_window``).

    Zero until the window holds T steps of the current episode: before that it still holds the last
    episode's frames, which the reward does not score, and the encoder is confidently wrong about them."""
    window, full = scored_window(env, after_step=True)
    return torch.softmax(env.command.model.encode_logits(window), -1).flatten(1) * full[:, None]


def style_window_filled(env: LeggedEnv) -> torch.Tensor:
    """(num_envs, 1) in [0, 1]: the share of the style window that holds the current episode (privileged
    critic observation). The style reward, the largest positive term, pays nothing for the first T-1
    steps of every episode; without this the critic cannot tell those steps from the rest."""
    cmd = env.command
    return (cmd.valid.float() / cmd.T).clamp_max(1.0)[:, None]


def scored_window(env: LeggedEnv, after_step: bool = False) -> tuple[torch.Tensor, torch.Tensor]:
    """The style window (num_envs, T, D) raw features and whether it holds T steps of the current
    episode (num_envs,) bool.

    Inside the step, where rewards are computed, the window ends at the state just simulated: the
    last T-1 stored frames and the current one. ``LatentStyleCommand.step`` then stores that frame,
    so observations and anything run after ``env.step`` returned (``after_step``) read the stored
    window, which is the one the reward scored; appending the current frame again there would
    score it twice and drop the oldest."""
    cmd = env.command
    if after_step:
        return cmd.window, cmd.valid >= cmd.T
    return cmd.window_with_current(), cmd.valid >= cmd.T - 1


def stepping_share(window: torch.Tensor, contact: slice) -> torch.Tensor:
    """(num_envs,) in [0, 1]: share of feet that are both in and out of contact within the window.

    ``window`` (num_envs, T, D) raw features, ``contact`` the columns of the 0/1 foot contacts."""
    down = window[:, :, contact] > 0.5  # (n, T, feet)
    return (down.any(1) & (~down).any(1)).float().mean(-1)


def style_agreement(env: LeggedEnv, stepping_gate: bool = False, after_step: bool = False) -> torch.Tensor:
    """(num_envs,) in [0, 1]: mean over code slots of the probability the encoder gives the commanded
    class for the world's own last T steps (window ending at the current state). Zero until the
    window holds T steps of the current episode.

    ``stepping_gate``: times the share of feet that lift and land within the window. The encoder has
    only seen gaits, and gives a robot standing still a bound code with more confidence than it gives
    bounding itself; every foot steps in 81-100 % of the data's windows, so the gate costs real gaits
    little and takes the reward from not stepping.
    ``after_step`` as in ``scored_window``."""
    cmd = env.command
    window, full = scored_window(env, after_step)
    probs = torch.softmax(cmd.model.encode_logits(window), -1)  # (n, n_codes, n_classes)
    agree = (probs * cmd.style).sum(-1).mean(-1)
    if stepping_gate:
        agree = agree * stepping_share(window, cmd.model.feature_slice("foot_contact"))
    return agree * full


def best_code_agreement(log_probs: torch.Tensor, codes: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """(num_envs,) in [0, 1]: the encoder's agreement with the code of ``codes`` it fits best.

    ``log_probs`` (num_envs, n_codes, n_classes) encoder log-probabilities, ``codes`` (num_envs, M, n_codes)
    class ids of each world's candidate codes, ``valid`` (num_envs, M) which candidates count (at least
    one per world). Agreement with one code is the geometric mean over slots of the probabilities of its
    classes: every slot has to agree, so two slots of another gait's code earn little."""
    per_slot = log_probs.gather(2, codes.transpose(1, 2))  # (n, n_codes, M)
    mean_log = per_slot.mean(1).masked_fill(~valid, float("-inf"))
    return mean_log.max(-1).values.exp()


def style_cluster_agreement(env: LeggedEnv, stepping_gate: bool = True, motion_scale: float | None = None,
                            after_step: bool = False) -> torch.Tensor:
    """(num_envs,) in [0, 1]: agreement of the encoder's code of the world's own last T steps with the
    best-fitting code of the commanded style's cluster (``LatentStyleCommand.style_cluster``: the
    library of the gait the commanded code was drawn from, or of the gait a planner world's planned
    code decodes to). Zero until the window holds T steps of the current episode.

    A library code names a gait at one phase and speed; a held code cannot match a gait through its
    cycle, so the best code of the cluster is taken. With the committed style model, on held-out data
    this pays the right gait 0.85-0.98 and a wrong one at most 0.0003, against 0.22-0.26 and 0.08-0.11
    for the held code's mean over slots.
    ``stepping_gate`` as in ``style_agreement``.

    ``motion_scale`` (normalized squared feature units; None: off): times ``exp(-d / motion_scale)``,
    ``d`` the distance from the window to the nearest decoded window of the cluster
    (``LatentStyleCommand.style_motion_distance``). The encoder alone can be fooled: a policy trained
    without this factor earned agreement 0.87-0.93 (the data: 0.85-0.98) with windows 6-14 from every
    decoded library window (the data's: 0.46-1.0), crouched and with none of the gait's foot pattern. A code
    names a motion the decoder can show; this asks the window to look like it. ``after_step`` as in
    ``scored_window``."""
    cmd = env.command
    window, full = scored_window(env, after_step)
    log_probs = torch.log_softmax(cmd.model.encode_logits(window), -1)
    codes, valid = cmd.style_cluster()
    agree = best_code_agreement(log_probs, codes, valid)
    if stepping_gate:
        agree = agree * stepping_share(window, cmd.model.feature_slice("foot_contact"))
    if motion_scale is not None:
        agree = agree * torch.exp(-cmd.style_motion_distance(window) / motion_scale)
    return agree * full


def style_match(env: LeggedEnv, after_step: bool = False) -> torch.Tensor:
    """(num_envs,) share of slots where the encoder's argmax equals the commanded class (for logs and
    tests); ``after_step`` as in ``scored_window``."""
    cmd = env.command
    window, full = scored_window(env, after_step)
    code = cmd.model.encode_logits(window).argmax(-1)
    return (code == cmd.style.argmax(-1)).float().mean(-1) * full
