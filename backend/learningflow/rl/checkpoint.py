"""Checkpoints: one zip holding the SB3 model (policy + optimizer), replay buffer, RNG states, counters.

Written to a temporary file, fsynced and renamed, so a crash never leaves half a checkpoint;
an unreadable file raises CheckpointError and touches nothing else.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import pickle
import random
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

FORMAT = "learningflow-checkpoint"
VERSION = 1


class CheckpointError(RuntimeError):
    """A checkpoint that is missing or cannot be loaded."""


@dataclass
class TrainState:
    """Counters and schedule state carried from stage to stage."""

    algorithm: str = "ppo"
    scenario: str = ""
    episodes: int = 0  # finished episodes over all stages
    timesteps: int = 0
    stages: int = 0
    eps: float = 0.0  # eps of the last stage
    settings: dict = field(default_factory=dict)  # AlgoSettings of the run
    format: str = FORMAT
    version: int = VERSION


@dataclass
class Checkpoint:
    state: TrainState
    model: bytes  # SB3 zip
    rng: dict  # global RNG states (torch, numpy, random) and the learner's action-space RNG
    replay_buffer: bytes | None = None


def capture_rng(model) -> dict:
    return {
        "torch": torch.get_rng_state(),
        "numpy": np.random.get_state(),
        "random": random.getstate(),
        "action_space": model.action_space.np_random.bit_generator.state,
    }


def restore_rng(model, rng: dict) -> None:
    torch.set_rng_state(rng["torch"])
    np.random.set_state(rng["numpy"])
    random.setstate(rng["random"])
    model.action_space.np_random.bit_generator.state = rng["action_space"]


def save_checkpoint(model, state: TrainState, path: Path) -> str:
    """Write the checkpoint atomically; returns its sha256."""
    path.parent.mkdir(parents=True, exist_ok=True)
    model_bytes = io.BytesIO()
    model.save(model_bytes)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("state.json", json.dumps(asdict(state), indent=1))
            zf.writestr("model.zip", model_bytes.getvalue())
            zf.writestr("rng.pkl", pickle.dumps(capture_rng(model)))
            if getattr(model, "replay_buffer", None) is not None:
                buf = io.BytesIO()
                pickle.dump(model.replay_buffer, buf)
                zf.writestr("replay_buffer.pkl", buf.getvalue())
        with open(tmp, "rb") as fh:
            digest = hashlib.file_digest(fh, "sha256").hexdigest()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return digest


def read_checkpoint(path: Path) -> Checkpoint:
    """Read a checkpoint (or a plain SB3 PPO zip of the first skeleton) or raise CheckpointError."""
    path = Path(path)
    if not path.exists():
        raise CheckpointError(f"checkpoint {path} is missing; rerun the stage that writes it")
    try:
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
            if "state.json" not in names:
                if "data" in names and "policy.pth" in names:  # legacy: SB3's own PPO zip
                    return Checkpoint(state=TrainState(algorithm="ppo"), model=path.read_bytes(), rng={})
                raise CheckpointError(f"{path} is not a LearningFlow checkpoint (no state.json)")
            state = TrainState(**json.loads(zf.read("state.json")))
            if state.format != FORMAT or state.version > VERSION:
                raise CheckpointError(f"{path} has format {state.format} v{state.version}; this build reads v{VERSION}")
            replay = zf.read("replay_buffer.pkl") if "replay_buffer.pkl" in names else None
            return Checkpoint(state, zf.read("model.zip"), pickle.loads(zf.read("rng.pkl")), replay)
    except CheckpointError:
        raise
    except Exception as exc:  # truncated, corrupt or foreign file
        raise CheckpointError(
            f"checkpoint {path} cannot be read ({type(exc).__name__}: {exc}); "
            "it is corrupt or not a checkpoint; rerun the stage that writes it"
        ) from exc


def load_model(ckpt: Checkpoint, algo_class, env, path: Path):
    """Rebuild the SB3 model on `env` from a checkpoint; CheckpointError if it does not fit."""
    try:
        model = algo_class.load(io.BytesIO(ckpt.model), env=env, device="cpu")
    except Exception as exc:
        raise CheckpointError(
            f"checkpoint {path} does not load onto this environment ({type(exc).__name__}: {exc})"
        ) from exc
    if ckpt.replay_buffer is not None:
        buffer = pickle.loads(ckpt.replay_buffer)
        if buffer.n_envs == env.num_envs:  # else keep the fresh buffer: its layout is per env
            buffer.device = model.device
            model.replay_buffer = buffer
    if ckpt.rng:
        restore_rng(model, ckpt.rng)
    return model
