"""What a stage was trained with: the versions of the numeric stack and the CPU, stored with its checkpoint.

The same seed trains bit for bit the same policy only under the same versions of these packages on the same kind
of CPU (float rounding differs between releases and instruction sets), so an experiment says which it ran under
and warns when its runs were trained under more than one.
"""

from __future__ import annotations

import copy
import hashlib
import platform
from functools import lru_cache
from importlib import metadata

# The packages whose arithmetic is on a training step's path (the learner, the simulation, the MPC, the kernels).
NUMERIC_PACKAGES = (
    "torch",
    "numpy",
    "scipy",
    "numba",
    "llvmlite",
    "casadi",
    "stable-baselines3",
    "gymnasium",
    "highway-env",
)


def cpu_model(cpuinfo: str = "/proc/cpuinfo") -> tuple[str, str]:
    """The CPU's model name and a short digest of its instruction-set flags (Linux: /proc/cpuinfo; two CPUs of
    one name may differ in them, e.g. AVX-512); elsewhere what the platform says and no digest."""
    name, flags = "", ""
    try:
        with open(cpuinfo, encoding="utf-8") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                key, value = key.strip(), value.strip()
                if key == "model name" and not name:
                    name = value
                elif key in ("flags", "Features") and not flags:
                    flags = hashlib.sha256(" ".join(sorted(value.split())).encode()).hexdigest()[:8]
                if name and flags:
                    break
    except OSError:
        pass
    return name or platform.processor() or platform.machine() or "unknown", flags


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "not installed"


@lru_cache(maxsize=1)
def _environment() -> dict:
    cpu, flags = cpu_model()
    return {
        "packages": {name: _version(name) for name in NUMERIC_PACKAGES},
        "cpu": cpu,
        "cpu_flags": flags,
        "machine": platform.machine(),
        "python": platform.python_version(),
    }


def numerics_environment() -> dict:
    """This process's numeric stack as plain JSON types: package versions, CPU (name, flags digest), machine type
    and Python (read once per process; a copy each call)."""
    return copy.deepcopy(_environment())


def describe(environment: dict) -> str:
    """One line for reports: 'torch 2.13.0, numpy 2.4.6, ... on AMD EPYC (x86_64, flags 1a2b3c4d), Python 3.11.7'."""
    packages = ", ".join(f"{name} {version}" for name, version in environment.get("packages", {}).items())
    flags = f", flags {environment['cpu_flags']}" if environment.get("cpu_flags") else ""
    return (
        f"{packages} on {environment.get('cpu', 'an unknown CPU')} ({environment.get('machine', '?')}{flags}), "
        f"Python {environment.get('python', '?')}"
    )
