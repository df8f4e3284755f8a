"""Episode replay: play one episode of a stage's checkpoint and keep a bird's-eye trajectory of it
(road lanes, ego and surrounding vehicles, the chosen waypoint) for the browser to animate."""

from __future__ import annotations

import io
from pathlib import Path

LANE_STEP_M = 5.0  # spacing of the lane centre-line points
MAX_FRAMES = 2000


def _lanes(road) -> list[dict]:
    lanes = []
    for tos in road.network.graph.values():
        for lane_list in tos.values():
            for lane in lane_list:
                n = max(2, int(lane.length // LANE_STEP_M) + 1)
                points = [lane.position(lane.length * i / (n - 1), 0.0) for i in range(n)]
                lanes.append(
                    {"points": [[round(float(x), 2), round(float(y), 2)] for x, y in points], "width": lane.width_at(0)}
                )
    return lanes


def _vehicle(v) -> list[float]:
    return [round(float(v.position[0]), 2), round(float(v.position[1]), 2), round(float(v.heading), 3)]


def _frame(env, reward: float) -> dict:
    ego = env.vehicle
    frame = {
        "ego": _vehicle(ego) + [round(float(ego.speed), 2)],
        "others": [_vehicle(v) for v in env.road.vehicles if v is not ego],
        "reward": round(float(reward), 4),
    }
    decision = getattr(ego, "decision", None)
    if decision is not None and decision.path_id in getattr(env, "paths", {}):
        x, y = env.paths[decision.path_id].position(decision.waypoint_s, 0.0)
        frame["waypoint"] = [round(float(x), 2), round(float(y), 2)]
    return frame


def record_episode(checkpoint: Path, scenario: str, cell: str, seed: int) -> dict:
    """One deterministic-policy episode of `checkpoint` in `cell`, frame by frame."""
    from learningflow.rl.actions import ACTION_WRAPPERS
    from learningflow.rl.algorithms import ALGO_CLASSES
    from learningflow.rl.checkpoint import read_checkpoint
    from learningflow.rl.torch_setup import configure_torch
    from learningflow.sim.scenarios import make_env

    configure_torch()
    ckpt = read_checkpoint(Path(checkpoint))
    model = ALGO_CLASSES[ckpt.state.algorithm].load(io.BytesIO(ckpt.model), device="cpu")
    env = make_env(scenario, cell=cell)
    wrapper = ACTION_WRAPPERS[ckpt.state.algorithm]
    env = wrapper(env) if wrapper else env
    try:
        obs, _ = env.reset(seed=seed)
        raw = env.unwrapped
        frames, outcome, total = [_frame(raw, 0.0)], "timeout", 0.0
        while len(frames) < MAX_FRAMES:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            frames.append(_frame(raw, reward))
            if terminated or truncated:
                outcome = info.get("outcome", "timeout")
                break
        return {
            "scenario": scenario,
            "cell": cell,
            "seed": seed,
            "outcome": outcome,
            "return": round(total, 4),
            "dt": 1.0 / raw.config["policy_frequency"],
            "vehicle": {"length": float(raw.vehicle.LENGTH), "width": float(raw.vehicle.WIDTH)},
            "lanes": _lanes(raw.road),
            "frames": frames,
        }
    finally:
        env.close()


def store_replay(
    run_id: int,
    stage_index: int | None = None,
    cell: str | None = None,
    seed: int = 0,
    proposal_id: int | None = None,
    candidate: int | None = None,
):
    """Record one episode and keep it: of a stage's checkpoint (default: the latest) in a cell (default: the
    stage's), or of a reward candidate's short-evaluation policy (in the proposal's cell); recorded once each."""
    from sqlmodel import select

    from learningflow import runs
    from learningflow.sim.curriculum import all_cell_keys
    from learningflow.store.db import session_scope
    from learningflow.store.models import Replay

    with session_scope() as session:
        run = runs.get_run(session, run_id)
        if proposal_id is not None:
            path, index, default_cell = _candidate_policy(session, run, proposal_id, candidate)
        else:
            path, index, default_cell = _stage_policy(session, run, stage_index)
        cell = cell or default_cell
        if cell not in all_cell_keys():
            raise runs.WorkflowError(f"unknown cell {cell!r}; valid cells: {', '.join(all_cell_keys())}")
        existing = session.exec(
            select(Replay).where(
                Replay.run_id == run_id,
                Replay.stage_index == index,
                Replay.cell == cell,
                Replay.seed == seed,
                Replay.proposal_id == proposal_id,
                Replay.candidate == candidate,
            )
        ).first()
        if existing is not None:
            return existing
        scenario = run.scenario
    data = record_episode(Path(path), scenario, cell, seed)
    with session_scope() as session:
        replay = Replay(
            run_id=run_id,
            stage_index=index,
            cell=cell,
            seed=seed,
            outcome=data["outcome"],
            frames=len(data["frames"]),
            data=data,
            proposal_id=proposal_id,
            candidate=candidate,
        )
        session.add(replay)
        session.flush()
        session.refresh(replay)
        return replay


def _stage_policy(session, run, stage_index: int | None) -> tuple[str, int, str]:
    """Checkpoint path, stage and cell of a trained stage (default: the latest)."""
    from sqlmodel import select

    from learningflow import runs
    from learningflow.store.models import Checkpoint, Proposal, Stage

    query = select(Checkpoint).where(Checkpoint.run_id == run.id)
    if stage_index is not None:
        query = query.where(Checkpoint.stage_index == stage_index)
    checkpoint = session.exec(query.order_by(Checkpoint.stage_index.desc())).first()
    if checkpoint is None:
        which = f"stage {stage_index}" if stage_index is not None else "any stage"
        raise runs.Conflict(f"run {run.id} has no checkpoint for {which} yet; replay a trained stage")
    stage = session.exec(select(Stage).where(Stage.run_id == run.id, Stage.index == checkpoint.stage_index)).first()
    cell = (stage and session.get(Proposal, stage.proposal_id).curriculum_cell) or run.active_cell
    return checkpoint.path, checkpoint.stage_index, cell


def _candidate_policy(session, run, proposal_id: int, candidate: int | None) -> tuple[str, int, str]:
    """The kept short-evaluation policy of reward candidate `candidate` of a proposal of this run."""
    from learningflow import runs
    from learningflow.store.models import Proposal

    proposal = runs.get_row(session, Proposal, proposal_id, "proposal")
    if proposal.run_id != run.id:
        raise runs.Invalid(f"proposal {proposal_id} is of run {proposal.run_id}, not run {run.id}", "proposal_id")
    by_index = {c["index"]: c for c in proposal.candidates or []}
    kept = (by_index.get(candidate) or {}).get("evaluation", {}).get("checkpoint")
    if not kept or not Path(kept).exists():
        have = sorted(i for i, c in by_index.items() if c.get("evaluation", {}).get("checkpoint"))
        raise runs.Invalid(
            f"proposal {proposal_id} has no kept short-evaluation policy for candidate {candidate} "
            f"(candidates with one: {', '.join(map(str, have)) or 'none: only rounds that rank K > 1 keep them'})",
            "candidate",
        )
    return kept, proposal.stage_index, proposal.curriculum_cell
