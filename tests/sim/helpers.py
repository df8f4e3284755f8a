"""Scripted drivers shared by the scenario tests."""

from __future__ import annotations

KEEP, LEFT, RIGHT = 1, 0, 2  # lane-change sub-action indices
FAR, FULL, STOP = 4, 4, 0  # farthest waypoint, full speed, zero speed


def cruise(env):
    """Farthest waypoint, full speed, keep lane."""
    return [FAR, FULL, KEEP]


def merge(env):
    """Keep the ramp until the merge lane, then change left once, at full speed."""
    ego = env.unwrapped.vehicle
    on_ramp = ego.decision.path_id == 2
    return [FAR, FULL, LEFT if on_ramp and ego.position[0] > 235 else KEEP]


def stand(env):
    """Brake to a standstill and stay there."""
    return [0, STOP, KEEP]


def run_episode(env, policy, seed):
    """Roll one episode; returns (infos, observations)."""
    obs, _ = env.reset(seed=seed)
    infos, observations = [], [obs]
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(env))
        infos.append(info)
        observations.append(obs)
        done = terminated or truncated
    return infos, observations
