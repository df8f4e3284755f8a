"""Exact resume: stage 2 trained right after stage 1 equals stage 2 resumed in a new process."""

from __future__ import annotations

import io
import json
import os
import pickle
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import torch
from learningflow.rl.algorithms import ALGO_CLASSES
from learningflow.rl.checkpoint import CheckpointError, read_checkpoint
from learningflow.rl.trainer import train_stage

from tests.rl.helpers import spec

ROOT = Path(__file__).resolve().parents[2]

RESUME = """
import sys
from pathlib import Path
from tests.rl.helpers import spec
from learningflow.rl.trainer import train_stage
ckpt_in, out = Path(sys.argv[1]), Path(sys.argv[2])
train_stage(spec(out, ckpt_in=ckpt_in, seed=8, first=3), lambda batch: None)
"""


def _params(path: Path) -> dict[str, torch.Tensor]:
    ckpt = read_checkpoint(path)
    model = ALGO_CLASSES[ckpt.state.algorithm].load(io.BytesIO(ckpt.model), device="cpu")
    return {**model.policy.state_dict(), **{f"opt.{k}": v for k, v in _flat_opt(model.policy.optimizer)}}


def _flat_opt(optimizer):
    for pid, st in optimizer.state_dict()["state"].items():
        for key, value in st.items():
            yield f"{pid}.{key}", torch.as_tensor(value)


def test_two_stages_straight_equal_one_stage_then_resume_in_new_process(tmp_path):
    records: list = []
    first = train_stage(spec(tmp_path / "s0.zip"), records.extend)
    straight = train_stage(spec(tmp_path / "s1.zip", ckpt_in=first.checkpoint, seed=8, first=3), records.extend)
    assert [r.index for r in records] == list(range(6))
    assert straight.state.episodes == 6 and straight.state.stages == 2

    subprocess.run(
        [sys.executable, "-c", RESUME, str(first.checkpoint), str(tmp_path / "r1.zip")],
        cwd=ROOT,
        check=True,
        timeout=300,
    )
    a, b = _params(tmp_path / "s1.zip"), _params(tmp_path / "r1.zip")
    assert a.keys() == b.keys() and len(a) > 10
    for key in a:
        assert torch.equal(a[key], b[key]), key
    assert read_checkpoint(tmp_path / "r1.zip").state == straight.state
    # training changed the weights (the comparison is not between two untouched copies)
    p0 = _params(first.checkpoint)
    assert any(not torch.equal(p0[k], a[k]) for k in a if not k.startswith("opt."))


def test_checkpoint_restores_rng_and_counters(tmp_path):
    result = train_stage(spec(tmp_path / "s0.zip"), lambda b: None)
    expected = torch.rand(3)  # the draw right after the checkpoint was written
    torch.manual_seed(12345)
    ckpt = read_checkpoint(result.checkpoint)
    from learningflow.rl.checkpoint import load_model
    from learningflow.rl.envs import build_vec_env

    env = build_vec_env(
        "overtaking",
        reward_code=None,
        cell="low/normal",
        eps=0.0,
        seed=1,
        n_envs=1,
        env_config={"low_level": "highway"},
    )
    try:
        model = load_model(ckpt, ALGO_CLASSES["ppo"], env, result.checkpoint)
    finally:
        env.close()
    assert torch.equal(torch.rand(3), expected)
    assert model.num_timesteps == result.timesteps == ckpt.state.timesteps
    assert ckpt.state.episodes == 3 and ckpt.state.eps == 0.3


def test_older_stage_checkpoint_still_loads_and_trains(tmp_path):
    s0 = train_stage(spec(tmp_path / "s0.zip", episodes=2), lambda b: None)
    train_stage(spec(tmp_path / "s1.zip", ckpt_in=s0.checkpoint, episodes=2, seed=8, first=2), lambda b: None)
    # branch again from stage 0 (e.g. a rejected stage is redone): the older file is intact
    again = train_stage(spec(tmp_path / "s1b.zip", ckpt_in=s0.checkpoint, episodes=2, seed=9, first=2), lambda b: None)
    assert again.state.stages == 2 and again.state.episodes == 4


def test_plain_sb3_zip_of_the_skeleton_loads(tmp_path):
    s0 = train_stage(spec(tmp_path / "s0.zip", episodes=1), lambda b: None)
    legacy = tmp_path / "legacy.zip"
    legacy.write_bytes(read_checkpoint(s0.checkpoint).model)  # SB3's own zip, as the skeleton wrote it
    result = train_stage(spec(tmp_path / "s1.zip", ckpt_in=legacy, episodes=1, seed=8), lambda b: None)
    assert result.state.stages == 1 and result.timesteps > s0.timesteps


@pytest.mark.parametrize("damage", ["missing", "truncated", "garbage", "foreign_zip"])
def test_bad_checkpoint_is_a_clear_error_and_loses_nothing(tmp_path, damage):
    good = train_stage(spec(tmp_path / "s0.zip", episodes=1), lambda b: None)
    before = good.checkpoint.read_bytes()
    bad = tmp_path / "bad.zip"
    if damage == "truncated":
        bad.write_bytes(before[: len(before) // 2])
    elif damage == "garbage":
        bad.write_bytes(b"not a zip at all")
    elif damage == "foreign_zip":
        with zipfile.ZipFile(bad, "w") as zf:
            zf.writestr("hello.txt", "hi")
    out = tmp_path / "s1.zip"
    records: list = []
    with pytest.raises(CheckpointError, match="missing|cannot be read|not a LearningFlow checkpoint") as info:
        train_stage(spec(out, ckpt_in=bad, episodes=1), records.extend)
    assert str(bad) in str(info.value)
    assert not out.exists() and records == []
    assert good.checkpoint.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["s0.zip"] + (["bad.zip"] if damage != "missing" else [])
    )


def test_checkpoint_of_another_algorithm_is_refused(tmp_path):
    s0 = train_stage(spec(tmp_path / "s0.zip", episodes=1), lambda b: None)
    with pytest.raises(CheckpointError, match="holds a ppo policy"):
        train_stage(spec(tmp_path / "s1.zip", ckpt_in=s0.checkpoint, episodes=1, algorithm="dqn"), lambda b: None)


def test_stage_without_learner_settings_continues_the_checkpoint_learner(tmp_path):
    s0 = train_stage(spec(tmp_path / "s0.zip", episodes=1, algorithm="dqn"), lambda b: None)
    follow = spec(tmp_path / "s1.zip", ckpt_in=s0.checkpoint, episodes=1, seed=8)
    follow.algo = None  # e.g. the reward ranker's short evaluation, which does not know the run's learner
    assert train_stage(follow, lambda b: None).state.algorithm == "dqn"


def _rewrite(src: Path, dst: Path, change) -> None:
    """Copy a checkpoint zip member by member, `change(name, data)` deciding each (None drops it)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for name in zin.namelist():
            data = change(name, zin.read(name))
            if data is not None:
                zout.writestr(name, data)


class _Plant:
    """A pickle that runs a command when loaded: what a crafted checkpoint would carry."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_a_crafted_pickle_in_an_old_checkpoint_is_never_loaded(tmp_path):
    good = train_stage(spec(tmp_path / "s0.zip", episodes=1), lambda b: None)
    marker, crafted = tmp_path / "pwned", tmp_path / "crafted.zip"

    def as_version_1(name, data):
        if name == "state.json":
            return json.dumps({**json.loads(data), "version": 1})
        return None if name in ("manifest.json", "rng.json") else data

    _rewrite(good.checkpoint, crafted, as_version_1)
    with zipfile.ZipFile(crafted, "a") as zf:
        zf.writestr("rng.pkl", pickle.dumps(_Plant(marker)))
    ckpt = read_checkpoint(crafted)
    assert ckpt.rng == {} and not marker.exists()  # version 1: the RNG pickle is not read at all
    again = train_stage(spec(tmp_path / "s1.zip", ckpt_in=crafted, episodes=1, seed=8), lambda b: None)
    assert not marker.exists() and read_checkpoint(again.checkpoint).state.version == 2  # rewritten as JSON
    with zipfile.ZipFile(again.checkpoint) as zf:
        assert not any(name.endswith(".pkl") for name in zf.namelist() if name != "replay_buffer.pkl")


@pytest.mark.parametrize("tamper", ["changed", "unlisted", "no_manifest"])
def test_a_checkpoint_that_does_not_match_its_manifest_is_refused(tmp_path, tamper):
    good = train_stage(spec(tmp_path / "s0.zip", episodes=1), lambda b: None)
    bad = tmp_path / "bad.zip"

    def change(name, data):
        if tamper == "changed" and name == "rng.json":
            return data.replace(b'"pos": ', b'"pos": 1')
        if tamper == "no_manifest" and name == "manifest.json":
            return None
        return data

    _rewrite(good.checkpoint, bad, change)
    if tamper == "unlisted":
        with zipfile.ZipFile(bad, "a") as zf:
            zf.writestr("extra.pkl", b"\x80\x04N.")
    with pytest.raises(CheckpointError, match="manifest|SHA-256") as info:
        read_checkpoint(bad)
    assert str(bad) in str(info.value) and "retrain" in str(info.value)
