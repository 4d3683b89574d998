"""PPO settings for rsl-rl 5.5's OnPolicyRunner, as a dataclass that key=value overrides can reach."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field


@dataclass
class PpoCfg:
    num_learning_epochs: int = 5
    num_mini_batches: int = 4
    clip_param: float = 0.2
    gamma: float = 0.99
    lam: float = 0.95
    value_loss_coef: float = 1.0
    entropy_coef: float = 0.01
    learning_rate: float = 1.0e-3
    max_grad_norm: float = 1.0
    schedule: str = "adaptive"
    desired_kl: float = 0.01
    use_clipped_value_loss: bool = True


@dataclass
class AgentCfg:
    max_iterations: int = 1500
    num_steps_per_env: int = 24
    save_interval: int = 50
    experiment_name: str = "legged_lab"
    actor_hidden_dims: list[int] = field(default_factory=lambda: [512, 256, 128])
    critic_hidden_dims: list[int] = field(default_factory=lambda: [512, 256, 128])
    activation: str = "elu"
    init_noise_std: float = 1.0
    max_noise_std: float | None = None
    """Upper bound of the action noise std, in action units (None: unbounded). rsl-rl clamps the
    std where it uses it; the runner also projects the learned parameter onto the bound after each
    update, so a std that reaches the ceiling can still come down from it."""
    min_noise_std: float | None = None
    """Lower bound of the action noise std, in action units (None: rsl-rl's 1e-6). Held the same
    way as the ceiling. Its use: resuming a policy whose noise has collapsed (e.g. 0.4) with a floor
    such as 0.6 raises the noise from the first rollout on, so the continued training explores again."""
    obs_normalization: bool = True
    algorithm: PpoCfg = field(default_factory=PpoCfg)
    logger: str = "tensorboard"
    check_for_nan: bool = False
    """rsl-rl's NaN check of every step's observations, rewards and dones. Off by default: it reads a
    flag back to the host every step, which stalls a GPU rollout, and the env already resets every
    world whose state goes non-finite, zeroes its reward and counts it (``Health/nonfinite_*``; the
    runner warns, then stops, when they pile up)."""

    def to_runner_dict(self) -> dict:
        """The nested dict OnPolicyRunner reads."""

        def model(hidden):
            return {
                "class_name": "MLPModel",
                "hidden_dims": list(hidden),
                "activation": self.activation,
                "obs_normalization": self.obs_normalization,
            }

        actor = model(self.actor_hidden_dims)
        actor["distribution_cfg"] = {"class_name": "GaussianDistribution", "init_std": self.init_noise_std}
        # rsl-rl's own default range (1e-6, 1e6) for a side left open
        actor["distribution_cfg"]["std_range"] = (1e-6 if self.min_noise_std is None else float(self.min_noise_std),
                                                  1e6 if self.max_noise_std is None else float(self.max_noise_std))
        return {
            "num_steps_per_env": self.num_steps_per_env,
            "save_interval": self.save_interval,
            "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
            "algorithm": {"class_name": "PPO", **asdict(self.algorithm)},
            "actor": actor,
            "critic": model(self.critic_hidden_dims),
            "logger": self.logger,
            "experiment_name": self.experiment_name,
            "check_for_nan": self.check_for_nan,
        }


LOGGERS = ("tensorboard", "wandb", "neptune")


def agent_error(cfg: AgentCfg) -> str | None:
    """The first PPO setting rsl-rl would fail on deep inside (or silently misuse), as a message that
    names the ``agent.`` key and what it expects; None when all are valid."""
    from rsl_rl.utils import resolve_nn_activation

    ppo = cfg.algorithm
    for key, value in (("num_learning_epochs", ppo.num_learning_epochs), ("num_mini_batches", ppo.num_mini_batches)):
        if not (isinstance(value, int) and value >= 1):
            return f"agent.algorithm.{key}: expected a positive integer, got {value!r}"
    positive = {"learning_rate": ppo.learning_rate, "clip_param": ppo.clip_param, "max_grad_norm": ppo.max_grad_norm,
                "desired_kl": ppo.desired_kl}
    for key, value in positive.items():
        if not (math.isfinite(value) and value > 0):
            return f"agent.algorithm.{key}: expected a positive number, got {value!r}"
    for key, value in (("gamma", ppo.gamma), ("lam", ppo.lam)):
        if not 0 <= value <= 1:
            return f"agent.algorithm.{key}: expected a discount in [0, 1], got {value!r}"
    for key, value in (("value_loss_coef", ppo.value_loss_coef), ("entropy_coef", ppo.entropy_coef)):
        if not (math.isfinite(value) and value >= 0):
            return f"agent.algorithm.{key}: expected a number >= 0, got {value!r}"
    if ppo.schedule not in ("adaptive", "fixed"):
        return f"agent.algorithm.schedule: expected 'adaptive' or 'fixed', got {ppo.schedule!r}"
    if not (math.isfinite(cfg.init_noise_std) and cfg.init_noise_std > 0):
        return f"agent.init_noise_std: expected a positive number, got {cfg.init_noise_std!r}"
    if cfg.max_noise_std is not None and not (math.isfinite(cfg.max_noise_std) and cfg.max_noise_std >= cfg.init_noise_std):
        return (f"agent.max_noise_std: expected null or a number >= agent.init_noise_std ({cfg.init_noise_std!r}), "
                f"got {cfg.max_noise_std!r}")
    if cfg.min_noise_std is not None and not (math.isfinite(cfg.min_noise_std)
                                              and 0 < cfg.min_noise_std <= cfg.init_noise_std):
        return (f"agent.min_noise_std: expected null or a number in (0, agent.init_noise_std ({cfg.init_noise_std!r})], "
                f"got {cfg.min_noise_std!r}")
    for key in ("actor_hidden_dims", "critic_hidden_dims"):
        dims = getattr(cfg, key)
        if not (len(dims) >= 1 and all(isinstance(d, int) and d >= 1 for d in dims)):
            return f"agent.{key}: expected a non-empty list of positive layer widths, got {list(dims)!r}"
    try:
        resolve_nn_activation(cfg.activation)
    except ValueError as e:
        return f"agent.activation: {e}"
    if cfg.logger not in LOGGERS:
        return f"agent.logger: expected one of {', '.join(LOGGERS)}, got {cfg.logger!r}"
    return None
