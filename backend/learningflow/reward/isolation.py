"""Operating-system layer around reward code: the process that runs it restricts itself for good.

The Python-level checks (`validate`, `transform`, `guards`) are the first wall; this is the one
under it, applied in the dry-run process and in every training env process that runs a reward
program (never in the trainer or the web server):
- seccomp (libseccomp through `pyseccomp`): no new sockets (no network, no local services), no
  new processes (fork/vfork/exec refused; clone only for threads; clone3 answers ENOSYS so libc
  falls back to clone, whose flags seccomp can see);
- Landlock (the kernel's file-system sandbox, through `landlock`): read and execute anywhere,
  write only beneath the given directories (the run's own directory; none for a dry run);
- memory: an address-space limit on top of what the process maps now; CPU: the dry run limits
  its whole life (RLIMIT_CPU), a training env process each reward call (`CpuLimited`), since
  the process itself rightly runs as long as its stage.
Both kernel features are probed when `isolate` runs; it logs what it put in place (a missing one
as UNAVAILABLE, a warning), so a deployment sees what it runs with.
"""

from __future__ import annotations

import errno
import logging
import os
import resource
import signal
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from learningflow.reward.errors import RewardRuntimeError

# Imported here, before any restriction: finding libseccomp runs `ldconfig` in a child process.
try:
    import pyseccomp as seccomp
except (ImportError, OSError):  # no libseccomp on this system
    seccomp = None
try:
    import landlock
except ImportError:
    landlock = None

log = logging.getLogger(__name__)
ENV_SWITCH = "LEARNINGFLOW_OS_ISOLATION"  # "off" disables the layer (debugging only)
REFUSED = (errno.EACCES, errno.EPERM)
CLONE_THREAD = 0x00010000  # linux/sched.h: the new task shares the thread group (a thread)

# What a reward program may not do, and the errno it gets instead.
NO_SOCKETS = ("socket", "socketpair")
NO_PROCESSES = ("fork", "vfork", "execve", "execveat", "ptrace", "process_vm_writev")
# io_uring can open sockets and files behind seccomp's back; pidfds signal other processes.
NO_BYPASS = ("io_uring_setup", "io_uring_enter", "io_uring_register", "pidfd_open", "pidfd_send_signal", "pidfd_getfd")
# File metadata and truncation Landlock does not cover (or covers only from ABI 3): on files it may
# still hold open from start-up too.
NO_FILE_CHANGES = (
    "truncate", "ftruncate", "chmod", "fchmod", "fchmodat", "chown", "fchown", "fchownat", "lchown",
    "utime", "utimes", "utimensat", "futimesat", "setxattr", "lsetxattr", "fsetxattr",
    "removexattr", "lremovexattr", "fremovexattr",
)  # fmt: skip


@dataclass(frozen=True)
class IsolationReport:
    """What `isolate` put in place (for logs, the run page and the benchmark)."""

    seccomp: bool
    landlock_abi: int  # 0: not available
    writable: tuple[str, ...]
    memory_mb: int | None

    @property
    def summary(self) -> str:
        parts = [
            "seccomp: no sockets, no new processes" if self.seccomp else "seccomp: UNAVAILABLE",
            f"landlock ABI {self.landlock_abi}: writes only beneath {', '.join(self.writable) or 'nothing'}"
            if self.landlock_abi
            else "landlock: UNAVAILABLE (file system not restricted)",
        ]
        if self.memory_mb is not None:
            parts.append(f"address space +{self.memory_mb} MB")
        return "; ".join(parts)


def enabled() -> bool:
    """The layer is on unless LEARNINGFLOW_OS_ISOLATION=off."""
    value = os.environ.get(ENV_SWITCH, "on").strip().lower()
    if value not in ("on", "off"):
        raise ValueError(f"{ENV_SWITCH} must be 'on' or 'off', got {value!r}")
    return value == "on"


def landlock_abi() -> int:
    """The kernel's Landlock ABI version, 0 when it has none."""
    if landlock is None:
        return 0
    try:
        return int(landlock.landlock_abi_version())
    except OSError:  # no Landlock in this kernel
        return 0


def _seccomp() -> bool:
    """Install the syscall filter; False when libseccomp or the kernel's seccomp is missing."""
    if seccomp is None:
        return False
    try:
        f = seccomp.SyscallFilter(defaction=seccomp.ALLOW)
        for call in NO_SOCKETS:
            f.add_rule(seccomp.ERRNO(errno.EACCES), call)
        for call in NO_PROCESSES + NO_BYPASS + NO_FILE_CHANGES:
            f.add_rule(seccomp.ERRNO(errno.EPERM), call)
        # clone(flags, ...): refused unless CLONE_THREAD is set (threads stay possible).
        f.add_rule(seccomp.ERRNO(errno.EPERM), "clone", seccomp.Arg(0, seccomp.MASKED_EQ, CLONE_THREAD, 0))
        # clone3 takes its flags in a struct seccomp cannot read: ENOSYS makes libc use clone.
        f.add_rule(seccomp.ERRNO(errno.ENOSYS), "clone3")
        # Signals only to itself (pid 0 and negative pids mean groups: refused), so a reward
        # cannot stop the trainer or the worker that started it.
        me = os.getpid()
        f.add_rule(seccomp.ERRNO(errno.EPERM), "kill", seccomp.Arg(0, seccomp.NE, me))
        f.add_rule(seccomp.ERRNO(errno.EPERM), "tgkill", seccomp.Arg(0, seccomp.NE, me))
        f.add_rule(seccomp.ERRNO(errno.EPERM), "tkill")
        for call in ("rt_sigqueueinfo", "rt_tgsigqueueinfo"):
            f.add_rule(seccomp.ERRNO(errno.EPERM), call, seccomp.Arg(0, seccomp.NE, me))
        f.load()  # also sets no_new_privs, which Landlock needs too
        return True
    except (OSError, RuntimeError):
        return False


def _landlock(writable: Sequence[Path]) -> int:
    abi = landlock_abi()
    if not abi:
        return 0
    everything = landlock.FSAccess.all()
    read_only = landlock.FSAccess.READ_FILE | landlock.FSAccess.READ_DIR | landlock.FSAccess.EXECUTE
    ruleset = landlock.Ruleset(restrict_rules=everything)
    ruleset.allow("/", rules=read_only)
    for path in writable:
        ruleset.allow(str(path), rules=everything)
    ruleset.apply()
    return abi


def _limit_memory(memory_mb: int) -> None:
    """Address space: what is mapped now plus `memory_mb` (a reward that builds huge data fails)."""
    with open("/proc/self/status") as f:
        vm_kb = next(int(line.split()[1]) for line in f if line.startswith("VmSize:"))
    limit = vm_kb * 1024 + memory_mb * 1024 * 1024
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def isolate(writable: Sequence[str | Path] = (), memory_mb: int | None = None) -> IsolationReport:
    """Restrict this process for the rest of its life (irreversible: call it after start-up).

    Landlock goes first: its rules are built with open() calls the filter would not mind, but
    both must be in place before any reward code runs.
    """
    paths = tuple(Path(p).resolve() for p in writable)
    for path in paths:
        if not path.is_dir():
            raise ValueError(f"writable path {path} is not a directory")
    if memory_mb is not None:
        _limit_memory(memory_mb)
    abi = _landlock(paths)
    seccomp_on = _seccomp()
    report = IsolationReport(seccomp_on, abi, tuple(map(str, paths)), memory_mb)
    (log.info if seccomp_on and abi else log.warning)("reward sandbox, process %d: %s", os.getpid(), report.summary)
    return report


CALL_CPU_SECONDS = 2.0  # CPU time one reward call may use in a training env process


class CpuLimited:
    """A reward program whose every call may use at most `seconds` of CPU time.

    The Python-level work budget stops long loops first; this catches what gets past it: at
    `seconds` of CPU (ITIMER_PROF) the call raises RewardRuntimeError; at `seconds` + `grace` of
    user CPU (ITIMER_VIRTUAL, default action: terminate) the kernel ends the process, for code
    that swallows the error or never returns to Python (a long C call). Four system calls per
    call. Main thread only, as signals are.
    """

    def __init__(self, program, seconds: float = CALL_CPU_SECONDS, grace: float = 1.0) -> None:
        self.program, self.seconds, self.grace = program, seconds, grace
        signal.signal(signal.SIGPROF, self._expired)
        signal.signal(signal.SIGVTALRM, signal.SIG_DFL)

    def _expired(self, signum, frame) -> None:
        raise RewardRuntimeError(
            f"reward code used more than {self.seconds:g} s of CPU in one call; a reward must be a quick "
            "computation over the state (no long loops)"
        )

    def __call__(self, state):
        signal.setitimer(signal.ITIMER_VIRTUAL, self.seconds + self.grace)
        signal.setitimer(signal.ITIMER_PROF, self.seconds)
        try:
            return self.program(state)
        finally:
            signal.setitimer(signal.ITIMER_PROF, 0)
            signal.setitimer(signal.ITIMER_VIRTUAL, 0)


def refusal_hint(exc: BaseException) -> str:
    """A sentence for a reward's OSError the sandbox caused (empty for other errors)."""
    if isinstance(exc, OSError) and exc.errno in REFUSED:
        return (
            " (the sandbox refuses network access, new processes and file writes: a reward program "
            "may only compute from its state)"
        )
    if isinstance(exc, OSError) and exc.errno == errno.ENOSYS:
        return " (the sandbox refuses new processes: a reward program may only compute from its state)"
    return ""
