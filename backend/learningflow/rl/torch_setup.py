"""Process-wide torch settings for our small CPU policies, set once wherever a policy runs."""

from __future__ import annotations

import torch


def configure_torch(*, deterministic: bool = False) -> None:
    """One intra-op thread (the env processes have the other cores) and no argument checks in torch.distributions.

    The checks re-validate every action distribution's logits on every step: with them a PPO forward on the
    MultiDiscrete policy costs 0.96 ms, without 0.53 ms (docs/benchmarks.md); they check, they never change a value.
    """
    torch.set_num_threads(1)
    torch.distributions.Distribution.set_default_validate_args(False)
    if deterministic:
        # The eager flag torch.use_deterministic_algorithms sets, without its other half: it also imports
        # torch._inductor to set the compiler's flag, 2-3 s in every process that trains, and nothing here
        # compiles a model (no torch.compile), so that flag would never be read.
        torch._C._set_deterministic_algorithms(True)
