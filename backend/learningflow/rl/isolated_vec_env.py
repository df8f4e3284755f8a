"""SB3's SubprocVecEnv for env processes that run reward code: the trainer unpickles only plain data from them.

The OS layer (reward/isolation.py) cannot stop an env process from writing to the pipe it already holds, and
`multiprocessing` unpickles whatever arrives there, which can run code in the trainer. So after the handshake
(before it no reward code has run: env processes compile it at its first call) every message from an env
process goes through an unpickler that builds only containers, numbers, strings and numpy arrays.
"""

from __future__ import annotations

import io
import pickle

from stable_baselines3.common.vec_env import SubprocVecEnv

# Everything a step, reset, attribute or method reply needs: numpy arrays and scalars. Plain containers,
# numbers, strings and None need no globals at all.
ALLOWED = {
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "scalar"),
    ("numpy._core.numeric", "_frombuffer"),
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
}


class PlainDataUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str):
        if (module, name) not in ALLOWED:
            raise pickle.UnpicklingError(
                f"an env process sent {module}.{name}, which the trainer does not load: env processes that run "
                "reward code may send only plain data"
            )
        return super().find_class(module, name)


class PlainDataConnection:
    """A multiprocessing connection whose recv() loads only plain data (send and the rest pass through)."""

    def __init__(self, conn) -> None:
        self._conn = conn

    def recv(self):
        return PlainDataUnpickler(io.BytesIO(self._conn.recv_bytes())).load()

    def __getattr__(self, name):
        return getattr(self._conn, name)


class IsolatedSubprocVecEnv(SubprocVecEnv):
    """SubprocVecEnv whose replies after the handshake are loaded by `PlainDataUnpickler`."""

    def __init__(self, env_fns, start_method: str | None = None) -> None:
        super().__init__(env_fns, start_method=start_method)
        self.remotes = [PlainDataConnection(remote) for remote in self.remotes]
