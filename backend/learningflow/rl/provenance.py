"""What a stage was trained with: the versions of the numeric stack and the CPU, stored with its checkpoint.

The same seed trains bit for bit the same policy only under the same versions of these packages on the same kind
of CPU (float rounding differs between releases and instruction sets), so an experiment says which it ran under
and warns when its runs were trained under more than one.
"""

from __future__ import annotations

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


def cpu_model(cpuinfo: str = "/proc/cpuinfo") -> str:
    """The CPU's model name (Linux: /proc/cpuinfo), else what the platform says, else the machine type."""
    try:
        with open(cpuinfo, encoding="utf-8") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                if key.strip() == "model name" and value.strip():
                    return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "not installed"


@lru_cache(maxsize=1)
def numerics_environment() -> dict:
    """This process's numeric stack as plain JSON types: package versions, CPU, machine type and Python."""
    return {
        "packages": {name: _version(name) for name in NUMERIC_PACKAGES},
        "cpu": cpu_model(),
        "machine": platform.machine(),
        "python": platform.python_version(),
    }


def describe(environment: dict) -> str:
    """One line for reports: 'torch 2.13.0, numpy 2.4.6, ... on AMD EPYC (x86_64), Python 3.11.7'."""
    packages = ", ".join(f"{name} {version}" for name, version in environment.get("packages", {}).items())
    return (
        f"{packages} on {environment.get('cpu', 'an unknown CPU')} ({environment.get('machine', '?')}), "
        f"Python {environment.get('python', '?')}"
    )
