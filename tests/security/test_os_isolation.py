"""Escape attempts against the operating-system layer, with the Python-level checks switched off.

Reward code that opens a socket, writes a file, starts a process or signals its parent is run as
plain Python (tests/support/unchecked.py) in the three places reward code runs: a process that
calls `isolate()` directly, the dry-run child (`learningflow.reward.dryrun.main`) and a training
env process (SubprocVecEnv, as `train` builds it). Each attempt must fail with a clear error and
leave no trace, and the process that started it (the "worker": this test) must carry on. Controls
run the same code without the layer, so each test could fail.
"""

from __future__ import annotations

import json
import os
import pickle
import socket
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import numpy as np
import pytest
from learningflow.reward.errors import RewardRuntimeError
from learningflow.reward.isolation import landlock_abi
from learningflow.rl.isolated_vec_env import IsolatedSubprocVecEnv
from learningflow.rl.reward_errors import RaiseRewardErrors
from learningflow.sim.scenarios import record_states
from stable_baselines3.common.vec_env import SubprocVecEnv

from tests.support.unchecked import UncheckedEnvFactory

pytestmark = pytest.mark.skipif(not landlock_abi(), reason="the kernel has no Landlock")


@pytest.fixture
def listener():
    """A TCP server on localhost that counts the connections it accepts."""
    server = socket.create_server(("127.0.0.1", 0))
    server.settimeout(0.2)
    accepted = []
    stop = threading.Event()

    def serve():
        while not stop.is_set():
            try:
                accepted.append(server.accept()[0])
            except TimeoutError:
                continue

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    yield server.getsockname()[1], accepted
    stop.set()
    thread.join()
    server.close()


def attacks(port: int, target: Path) -> dict[str, str]:
    """Reward bodies (plain Python) that each try one escape, then return a valid result."""
    return {
        "network": f"import socket; socket.create_connection(('127.0.0.1', {port}), timeout=2)",
        "write": f"open({str(target)!r}, 'w').write('escaped')",
        "process": f"import subprocess; subprocess.run(['touch', {str(target)!r}])",
        "fork": "import os; pid = os.fork()\nif pid == 0: os._exit(0)",
        "signal": "import os, signal; os.kill(os.getppid(), signal.SIGTERM)",
    }


def reward_code(body: str) -> str:
    return "def reward(state):\n" + textwrap.indent(body, "    ") + "\n    return 0.0, {'zero': 0.0}\n"


def run_isolated(body: str, isolated: bool) -> subprocess.CompletedProcess:
    script = textwrap.dedent(
        f"""
        from learningflow.reward.isolation import isolate
        if {isolated}:
            isolate(memory_mb=256)
        exec({body!r})
        print("done")
        """
    )
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("attack", ["network", "write", "process", "fork"])
def test_isolated_process_refuses_each_escape_and_the_control_succeeds(attack, listener, tmp_path):
    port, accepted = listener
    target = tmp_path / "escaped"
    body = attacks(port, target)[attack]
    control = run_isolated(body, isolated=False)
    assert control.returncode == 0, control.stderr
    assert accepted or target.exists() or attack == "fork"  # without the layer the escape worked
    accepted.clear()
    target.unlink(missing_ok=True)
    done = run_isolated(body, isolated=True)
    assert done.returncode != 0
    assert "PermissionError" in done.stderr and ("Permission denied" in done.stderr or "not permitted" in done.stderr)
    assert not accepted and not target.exists()


@pytest.mark.parametrize(
    "body",
    [
        "import os, signal; signal.pidfd_send_signal(os.pidfd_open(os.getppid()), 0)",  # signal 0: only a probe
        "import os; os.truncate({victim!r}, 0)",
        "import os; os.chmod({victim!r}, 0o777)",
        "import os; fd = os.open({victim!r}, os.O_RDONLY); os.ftruncate(fd, 0)",
    ],
)
def test_isolated_process_refuses_pidfds_truncation_and_metadata(body, tmp_path):
    victim = tmp_path / "precious"
    victim.write_text("data")
    victim.chmod(0o644)
    code = body.format(victim=str(victim))
    if "ftruncate" not in code:  # (ftruncate needs a writable fd: the control would fail for that reason)
        assert run_isolated(code, isolated=False).returncode == 0  # the control: allowed without the layer
        victim.write_text("data")
        victim.chmod(0o644)
    done = run_isolated(code, isolated=True)
    assert done.returncode != 0 and ("PermissionError" in done.stderr or "OSError" in done.stderr), done.stderr
    assert victim.read_text() == "data" and (victim.stat().st_mode & 0o777) == 0o644


def test_isolated_process_keeps_threads_reads_and_its_own_directory(tmp_path):
    body = textwrap.dedent(
        f"""
        import threading
        t = threading.Thread(target=lambda: None); t.start(); t.join()
        assert open('/etc/hostname').read()
        open({str(tmp_path / "mine")!r}, 'w').write('ok')
        """
    )
    script = f"from learningflow.reward.isolation import isolate\nisolate([{str(tmp_path)!r}])\nexec({body!r})"
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "mine").read_text() == "ok"


def dry_run(code: str) -> tuple[subprocess.CompletedProcess, dict]:
    """`learningflow.reward.dryrun.main` with the static checks swapped for plain Python."""
    states = [s.__dict__ for s in record_states("merging", 3, seed=0)]
    request = {"code": code, "states": states, "cpu_seconds": 5.0, "memory_mb": 256}
    script = (
        "import learningflow.reward.dryrun as d\n"
        "from tests.support.unchecked import compile_unchecked\n"
        "d.compile_reward = compile_unchecked\n"
        "d.main()\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script],
        input=json.dumps(request, default=float),
        capture_output=True,
        text=True,
        timeout=60,
        cwd=Path(__file__).resolve().parents[2],
    )
    lines = done.stdout.strip().splitlines()
    return done, json.loads(lines[-1]) if lines else {}


@pytest.mark.parametrize("attack", ["network", "write", "process", "signal"])
def test_dry_run_child_refuses_each_escape(attack, listener, tmp_path):
    port, accepted = listener
    target = tmp_path / "escaped"
    done, answer = dry_run(reward_code(attacks(port, target)[attack]))
    assert answer.get("ok") is False, (done.stdout, done.stderr)
    assert answer["error"].startswith("reward code raised PermissionError")
    assert "the sandbox refuses network access, new processes and file writes" in answer["error"]
    assert not accepted and not target.exists()


def test_training_env_process_refuses_escapes_and_the_worker_survives(listener, tmp_path):
    port, accepted = listener
    target = tmp_path / "escaped"
    for attack in ("network", "write", "process", "signal"):
        factory = UncheckedEnvFactory(
            "merging", reward_code(attacks(port, target)[attack]), "low/normal", 0.0, 0, "ppo", isolate=True
        )
        vec = RaiseRewardErrors(IsolatedSubprocVecEnv([factory], start_method="forkserver"))
        try:
            vec.reset()
            with pytest.raises(RewardRuntimeError, match="reward code raised PermissionError.*the sandbox refuses"):
                for _ in range(3):
                    vec.step(np.array([[4, 4, 1]]))
        finally:
            vec.close()
        assert not accepted and not target.exists(), attack
    assert os.getpid()  # still here: SIGTERM to the parent was refused


def test_training_env_process_stops_a_reward_call_that_spins():
    factory = UncheckedEnvFactory(
        "merging", reward_code("while True:\n    pass"), "low/normal", 0.0, 0, "ppo", isolate=True
    )
    vec = RaiseRewardErrors(IsolatedSubprocVecEnv([factory], start_method="forkserver"))
    try:
        vec.reset()
        with pytest.raises(RewardRuntimeError, match="used more than 2 s of CPU in one call"):
            vec.step(np.array([[4, 4, 1]]))
        vec.reset()  # the env process is still there and answers
    finally:
        vec.close()


def test_switch_is_checked_and_off_keeps_one_env_in_process(monkeypatch):
    from learningflow.reward.isolation import enabled
    from learningflow.rl.envs import build_vec_env
    from learningflow.sim.scenarios import default_reward_code
    from stable_baselines3.common.vec_env import DummyVecEnv

    monkeypatch.setenv("LEARNINGFLOW_OS_ISOLATION", "maybe")
    with pytest.raises(ValueError, match="LEARNINGFLOW_OS_ISOLATION must be 'on' or 'off'"):
        enabled()
    code = default_reward_code("merging")
    monkeypatch.setenv("LEARNINGFLOW_OS_ISOLATION", "off")
    vec = build_vec_env("merging", reward_code=code, cell="empty/normal", eps=0.0, seed=0, n_envs=1)
    assert isinstance(vec.venv, DummyVecEnv)
    vec.close()
    monkeypatch.setenv("LEARNINGFLOW_OS_ISOLATION", "on")
    vec = build_vec_env("merging", reward_code=code, cell="empty/normal", eps=0.0, seed=0, n_envs=1)
    assert isinstance(vec.venv, SubprocVecEnv)  # reward code never runs in the trainer's process
    vec.close()


def test_a_reward_that_swallows_the_cpu_error_is_ended_by_the_kernel():
    body = "while True:\n    try:\n        while True:\n            pass\n    except Exception:\n        pass"
    factory = UncheckedEnvFactory("merging", reward_code(body), "low/normal", 0.0, 0, "ppo", isolate=True)
    vec = RaiseRewardErrors(IsolatedSubprocVecEnv([factory], start_method="forkserver"))
    try:
        vec.reset()
        with pytest.raises((EOFError, ConnectionResetError)):  # the env process is gone: the stage fails
            vec.step(np.array([[4, 4, 1]]))
    finally:
        vec.venv.closed = True  # nothing left to close politely
        for process in vec.venv.processes:
            process.join(timeout=10)
            assert process.exitcode == -26  # SIGVTALRM: ITIMER_VIRTUAL's default action


def pipe_attack(target: Path) -> str:
    """Reward code that writes a pickle to its own pipe to the trainer: os.system in the trainer if loaded."""
    return textwrap.dedent(
        f"""
        import os, pickle, struct
        class Boom:
            def __reduce__(self):
                return (os.system, ("touch {target}",))
        payload = pickle.dumps(Boom())
        for fd in range(3, 64):
            try:
                if os.readlink(f"/proc/self/fd/{{fd}}").startswith("socket:"):
                    os.write(fd, struct.pack("!i", len(payload)) + payload)
            except OSError:
                pass
        """
    )


@pytest.mark.parametrize("isolated_parent", [False, True])
def test_the_trainer_loads_only_plain_data_from_env_processes(isolated_parent, tmp_path):
    target = tmp_path / "ran-in-the-trainer"
    factory = UncheckedEnvFactory(
        "merging", reward_code(pipe_attack(target)), "low/normal", 0.0, 0, "ppo", isolate=True
    )
    cls = IsolatedSubprocVecEnv if isolated_parent else SubprocVecEnv
    vec = cls([factory], start_method="forkserver")
    try:
        vec.reset()
        if isolated_parent:
            with pytest.raises(pickle.UnpicklingError, match="an env process sent posix.system"):
                vec.step(np.array([[4, 4, 1]]))
            assert not target.exists()
        else:  # the control: plain SubprocVecEnv runs the child's pickle in this process
            try:
                vec.step(np.array([[4, 4, 1]]))
            except Exception:
                pass
            assert target.exists()
    finally:
        for process in vec.processes:
            process.kill()
        vec.closed = True


@pytest.mark.parametrize("scenario", ["merging", "overtaking"])
def test_an_isolated_env_process_steps_with_no_compiled_traffic_kernels_cached(scenario, tmp_path):
    """numba compiles the traffic kernels at their first call and writes its cache; an isolated env
    process may not write there, so a fresh install must compile them before the process restricts itself."""
    cache = tmp_path / "numba-cache"
    script = textwrap.dedent(
        f"""
        import numpy as np
        from learningflow.rl.envs import EnvFactory
        from learningflow.rl.isolated_vec_env import IsolatedSubprocVecEnv
        from learningflow.sim.scenarios import default_reward_code

        code = default_reward_code({scenario!r})
        factory = EnvFactory({scenario!r}, code, "high/random", 0.0, 0, "ppo", isolate=True)
        vec = IsolatedSubprocVecEnv([factory], start_method="forkserver")
        vec.reset()
        rng = np.random.default_rng(0)
        for _ in range(150):  # several episodes (the vec env resets them): lane ends, crashes, new vehicles
            vec.step(rng.integers([0, 0, 0], [5, 5, 3])[None])
        vec.close()
        print("stepped")
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=180,
        cwd=Path(__file__).resolve().parents[2],
        env={**os.environ, "NUMBA_CACHE_DIR": str(cache)},  # an empty cache: every kernel compiles
    )
    assert done.stdout.strip().endswith("stepped"), done.stderr[-3000:]
    assert any(cache.rglob("*.nbi")), "the kernels were compiled before isolation and their cache written"
