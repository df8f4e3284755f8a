"""A small seeded regression run of the whole rule-based loop (the team plans, the stage trains, the memory grows):
its per-stage training success must stay within a band around the recorded curve, so a change to the team's rules
or to training that moves the curve is noticed. Highway-env's controller instead of the MPC keeps it short."""

from __future__ import annotations

from dataclasses import asdict

import pytest
from learningflow.agents.memory import Memory, summarize_stage
from learningflow.agents.offline import OfflineTeam
from learningflow.agents.team import PlanningContext, plan_proposal
from learningflow.reward import code_hash
from learningflow.rl.curriculum import Rehearsal, eps_at
from learningflow.rl.schedule import SEED_STRIDE
from learningflow.rl.trainer import StageSpec, train_stage
from learningflow.sim.scenarios import default_reward_code

STAGES, EPISODES, SEED = 4, 75, 0
# training success % per stage of this loop (merging, highway controller), measured when the rules were last changed
# (the timeout priced by the dominant failure, session 32)
# cells: empty/normal, empty/normal, low/random, medium/random (rehearsal share 0.5, weighted by what is left to learn)
RECORDED = [58.7, 84.0, 90.7, 85.3]
BAND = 15.0  # points either side: the machine's float order and library versions may shift a stage this much


def run_loop(tmp_path) -> tuple[list[float], list[str]]:
    memory, code, checkpoint = Memory(scenario="merging"), default_reward_code("merging"), None
    successes, cells = [], []
    for i in range(STAGES):
        ctx = PlanningContext(
            scenario="merging",
            stage_index=i,
            total_stages=STAGES,
            memory=memory,
            active_reward_code=code,
            eps=eps_at(i),
            dry_run=False,
            reward_due=i in (0, 2),
        )
        draft = plan_proposal(ctx, OfflineTeam())
        assert draft.error == ""
        code = draft.reward_code
        spec = StageSpec(
            scenario="merging",
            reward_code=code,
            cell=draft.cell,
            episodes=EPISODES,
            first_episode=i * EPISODES,
            eps=eps_at(i),
            seed=SEED + SEED_STRIDE * i,
            checkpoint_in=checkpoint,
            checkpoint_out=tmp_path / f"stage{i}.zip",
            n_envs=1,
            rehearsal=Rehearsal.model_validate(draft.rehearsal) if draft.rehearsal else None,
            env_config={"low_level": "highway"},
        )
        records = []
        train_stage(spec, records.extend)
        checkpoint = spec.checkpoint_out
        episodes = [asdict(r) for r in records]
        memory.stages.append(summarize_stage(i, draft.cell, episodes, code_hash(code)))
        successes.append(100.0 * sum(e["outcome"] == "success" for e in episodes) / len(episodes))
        cells.append(draft.cell)
    return successes, cells


@pytest.mark.slow
def test_the_rule_based_loop_stays_within_its_recorded_band(tmp_path):
    successes, cells = run_loop(tmp_path)
    print("stage success %:", [round(s, 1) for s in successes], "cells:", cells)
    assert cells[0] == "empty/normal"
    for stage, (got, recorded) in enumerate(zip(successes, RECORDED, strict=True)):
        assert abs(got - recorded) <= BAND, f"stage {stage}: {got:.1f}% success, recorded {recorded}% +- {BAND}"
