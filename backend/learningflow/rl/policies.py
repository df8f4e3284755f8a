"""Actor-critic policy with separate actor and critic learning rates (SB3 extension point, no fork).

`_build` replaces the optimizer by one with two parameter groups; SB3 keeps setting every
group's "lr" to the schedule value, so a step pre-hook rescales each group by its `lr_scale`.
"""

from __future__ import annotations

from stable_baselines3.common.policies import ActorCriticPolicy


def _apply_lr_scale(optimizer, args, kwargs) -> None:
    base = optimizer.param_groups[0]["lr"] / optimizer.param_groups[0]["lr_scale"]
    for group in optimizer.param_groups:
        group["lr"] = base * group["lr_scale"]


class SplitLRActorCriticPolicy(ActorCriticPolicy):
    """ActorCriticPolicy whose value network learns at `critic_lr_scale` times the actor rate."""

    def __init__(self, *args, critic_lr_scale: float = 2.0, **kwargs):
        self.critic_lr_scale = critic_lr_scale
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        critic = [*self.mlp_extractor.value_net.parameters(), *self.value_net.parameters()]
        critic_ids = {id(p) for p in critic}
        actor = [p for p in self.parameters() if id(p) not in critic_ids]
        lr = lr_schedule(1)
        self.optimizer = self.optimizer_class(
            [
                {"params": actor, "lr": lr, "lr_scale": 1.0},
                {"params": critic, "lr": lr * self.critic_lr_scale, "lr_scale": self.critic_lr_scale},
            ],
            lr=lr,
            **self.optimizer_kwargs,
        )
        self.optimizer.register_step_pre_hook(_apply_lr_scale)

    def _get_constructor_parameters(self) -> dict:
        return {**super()._get_constructor_parameters(), "critic_lr_scale": self.critic_lr_scale}
