"""PPO settings for rsl-rl 5.5's OnPolicyRunner, as a dataclass that key=value overrides can reach."""

from __future__ import annotations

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
    obs_normalization: bool = True
    algorithm: PpoCfg = field(default_factory=PpoCfg)
    logger: str = "tensorboard"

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
        return {
            "num_steps_per_env": self.num_steps_per_env,
            "save_interval": self.save_interval,
            "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
            "algorithm": {"class_name": "PPO", **asdict(self.algorithm)},
            "actor": actor,
            "critic": model(self.critic_hidden_dims),
            "logger": self.logger,
            "experiment_name": self.experiment_name,
            "check_for_nan": True,
        }
