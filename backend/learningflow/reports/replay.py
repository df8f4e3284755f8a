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
    import torch

    from learningflow.rl.actions import ACTION_WRAPPERS
    from learningflow.rl.algorithms import ALGO_CLASSES
    from learningflow.rl.checkpoint import read_checkpoint
    from learningflow.sim.scenarios import make_env

    torch.set_num_threads(1)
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
