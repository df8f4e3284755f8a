"""Child-process side of the dry run: limit itself, compile, call over the states, report as JSON.

Run as `python -m learningflow.reward.dryrun`; the request comes on stdin, the answer is
the last line on stdout. A first line `{"ready": true}` tells the parent the sandbox started, so
a later death is the reward code's doing, and an earlier one is the environment's.
"""

from __future__ import annotations

import json
import math
import resource
import statistics
import sys
import time
from typing import Any

from learningflow.reward.errors import RewardCodeError, RewardRuntimeError
from learningflow.reward.isolation import enabled as isolation_enabled
from learningflow.reward.isolation import isolate
from learningflow.reward.program import compile_reward
from learningflow.sim.reward_state import RewardState


def _limit_self(cpu_seconds: float, memory_mb: int) -> None:
    """CPU time from now on, address space on top of what the interpreter maps; no files, no forks."""
    used = resource.getrusage(resource.RUSAGE_SELF)
    soft = math.ceil(used.ru_utime + used.ru_stime + cpu_seconds)
    resource.setrlimit(resource.RLIMIT_CPU, (soft, soft + 1))
    with open("/proc/self/status") as f:
        vm_kb = next(int(line.split()[1]) for line in f if line.startswith("VmSize:"))
    limit = (vm_kb * 1024) + memory_mb * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    resource.setrlimit(resource.RLIMIT_FSIZE, (0, 0))  # no file can grow
    resource.setrlimit(resource.RLIMIT_NOFILE, (16, 16))
    resource.setrlimit(resource.RLIMIT_NPROC, (0, 0))  # no fork (not enforced for root)


def run(request: dict[str, Any]) -> dict[str, Any]:
    """Compile and call the code on every state; stop at the first failure."""
    try:
        program = compile_reward(request["code"])
    except RewardCodeError as exc:
        return {"ok": False, "phase": "compile", "error": exc.message, "lineno": exc.lineno}
    states = [RewardState(**s) for s in request["states"]]
    results: list[tuple[float, dict[str, float]]] = []
    times: list[float] = []
    for i, state in enumerate(states):
        t0 = time.perf_counter()
        try:
            results.append(program(state))
        except RewardRuntimeError as exc:
            return _failure(i, exc.message, exc.lineno, results)
        except MemoryError:
            return _failure(
                i,
                f"reward code ran out of memory (limit {request['memory_mb']} MB above the "
                "interpreter); do not build large lists, strings or arrays",
                None,
                results,
            )
        except RecursionError:
            return _failure(i, "reward code recursed too deeply; flatten the data", None, results)
        times.append(time.perf_counter() - t0)
    return {
        "ok": True,
        "phase": "run",
        "results": results,
        "call_us": 1e6 * statistics.median(times) if times else 0.0,  # robust to preemption
        "max_rss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
    }


def _failure(
    index: int, message: str, lineno: int | None, results: list[tuple[float, dict[str, float]]]
) -> dict[str, Any]:
    return {
        "ok": False,
        "phase": "run",
        "state_index": index,
        "error": message,
        "lineno": lineno,
        "results": results,
    }


def main() -> None:
    request = json.loads(sys.stdin.read())
    _limit_self(float(request["cpu_seconds"]), int(request["memory_mb"]))
    if isolation_enabled():
        isolate()  # no sockets, no processes, no writes anywhere (the answer goes out on stdout)
    sys.stdout.write(json.dumps({"ready": True}) + "\n")
    sys.stdout.flush()
    answer = run(request)
    sys.stdout.write(json.dumps(answer) + "\n")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
