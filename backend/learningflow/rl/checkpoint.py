"""Checkpoints: one zip holding the SB3 model (policy + optimizer), replay buffer, RNG states, counters.

Written to a temporary file, fsynced and renamed, so a crash never leaves half a checkpoint;
an unreadable file raises CheckpointError and touches nothing else. Our own parts are JSON (counters, RNG
states), never a pickle; `manifest.json` holds the SHA-256 of every member and a member that does not match
is refused. Version 1 files kept the RNG states as a pickle: it is not read (their RNG is not restored).
"""

from __future__ import annotations

import base64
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
VERSION = 2  # 2: RNG states as JSON and a manifest of member hashes (1: rng.pkl, no manifest)
MANIFEST = "manifest.json"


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
    environment: dict = field(default_factory=dict)  # numeric stack of the stage that wrote it (rl.provenance)
    format: str = FORMAT
    version: int = VERSION


@dataclass
class Checkpoint:
    state: TrainState
    model: bytes  # SB3 zip
    rng: dict  # global RNG states (torch, numpy, random) and the learner's action-space RNG
    replay_buffer: bytes | None = None


def capture_rng(model) -> dict:
    """The global RNG states (torch, numpy, random) and the learner's action-space RNG, as JSON types."""
    kind, keys, pos, has_gauss, cached_gaussian = np.random.get_state()
    version, internal, gauss_next = random.getstate()
    return {
        "torch": base64.b64encode(torch.get_rng_state().numpy().tobytes()).decode("ascii"),
        "numpy": {"kind": kind, "keys": keys.tolist(), "pos": pos, "has_gauss": has_gauss, "gauss": cached_gaussian},
        "random": {"version": version, "internal": list(internal), "gauss_next": gauss_next},
        "action_space": model.action_space.np_random.bit_generator.state,  # a dict of ints (PCG64)
    }


def restore_rng(model, rng: dict) -> None:
    torch.set_rng_state(torch.frombuffer(bytearray(base64.b64decode(rng["torch"])), dtype=torch.uint8))
    n, r = rng["numpy"], rng["random"]
    np.random.set_state((n["kind"], np.array(n["keys"], dtype=np.uint32), n["pos"], n["has_gauss"], n["gauss"]))
    random.setstate((r["version"], tuple(r["internal"]), r["gauss_next"]))
    model.action_space.np_random.bit_generator.state = rng["action_space"]


def save_checkpoint(model, state: TrainState, path: Path) -> str:
    """Write the checkpoint atomically; returns its sha256."""
    path.parent.mkdir(parents=True, exist_ok=True)
    model_bytes = io.BytesIO()
    model.save(model_bytes)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        members = {
            "state.json": json.dumps({**asdict(state), "format": FORMAT, "version": VERSION}, indent=1).encode(),
            "model.zip": model_bytes.getvalue(),
            "rng.json": json.dumps(capture_rng(model)).encode(),
        }
        if getattr(model, "replay_buffer", None) is not None:  # SB3 saves its buffers as a pickle too
            members["replay_buffer.pkl"] = pickle.dumps(model.replay_buffer)
        manifest = {name: hashlib.sha256(data).hexdigest() for name, data in members.items()}
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for name, data in members.items():
                zf.writestr(name, data)
            zf.writestr(MANIFEST, json.dumps(manifest, indent=1))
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
            if state.version < 2:  # its RNG states are a pickle: never unpickled, the RNG starts afresh
                replay = zf.read("replay_buffer.pkl") if "replay_buffer.pkl" in names else None
                return Checkpoint(state, zf.read("model.zip"), {}, replay)
            data = _verified(zf, names, path)
            return Checkpoint(state, data["model.zip"], json.loads(data["rng.json"]), data.get("replay_buffer.pkl"))
    except CheckpointError:
        raise
    except Exception as exc:  # truncated, corrupt or foreign file
        raise CheckpointError(
            f"checkpoint {path} cannot be read ({type(exc).__name__}: {exc}); "
            "it is corrupt or not a checkpoint; rerun the stage that writes it"
        ) from exc


def _verified(zf: zipfile.ZipFile, names: set[str], path: Path) -> dict[str, bytes]:
    """Every member the manifest lists, checked against its SHA-256; a missing, extra or changed one is refused."""
    if MANIFEST not in names:
        raise CheckpointError(f"checkpoint {path} has no {MANIFEST}: it was not written by LearningFlow; retrain it")
    manifest = json.loads(zf.read(MANIFEST))
    extra = names - set(manifest) - {MANIFEST}
    if extra or not {"state.json", "model.zip", "rng.json"} <= set(manifest):
        raise CheckpointError(f"checkpoint {path} does not match its manifest (members {sorted(names)}); retrain it")
    data = {}
    for name, digest in manifest.items():
        blob = zf.read(name)
        if hashlib.sha256(blob).hexdigest() != digest:
            raise CheckpointError(f"checkpoint {path}: {name} does not match its SHA-256 in {MANIFEST}; retrain it")
        data[name] = blob
    return data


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
