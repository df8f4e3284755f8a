"""Real processes the fault tests start, kill and restart: Celery workers and a TCP cut-off (a private Redis:
`learningflow.cli.local_processes.PrivateRedis`)."""

from __future__ import annotations

import socket
import subprocess
import threading

from learningflow.cli.local_processes import free_port

from tests.support.stack import REPO, Stack


def start_worker(stack: Stack, name: str) -> subprocess.Popen:
    """A Celery worker (threads pool, one slot) on the stack's broker and database."""
    from learningflow.cli.embedded import worker_command

    log = open(stack.logs / f"{name}.log", "w")  # noqa: SIM115 (closed with the process)
    return subprocess.Popen(worker_command(1), env=stack.env, cwd=REPO, stdout=log, stderr=subprocess.STDOUT)


class CutOff:
    """A loopback TCP forwarder to `target`; `cut()` drops every connection and refuses new ones."""

    def __init__(self, target_port: int):
        self.target_port, self.port = target_port, free_port()
        self._open = threading.Event()
        self._conns: list[socket.socket] = []
        self._lock = threading.Lock()
        self._server = socket.create_server(("127.0.0.1", self.port))
        threading.Thread(target=self._accept, daemon=True).start()
        self._open.set()

    def _accept(self) -> None:
        while True:
            try:
                client, _ = self._server.accept()
            except OSError:
                return
            if not self._open.is_set():
                client.close()
                continue
            try:
                upstream = socket.create_connection(("127.0.0.1", self.target_port), timeout=5)
            except OSError:
                client.close()
                continue
            with self._lock:
                self._conns += [client, upstream]
            for a, b in ((client, upstream), (upstream, client)):
                threading.Thread(target=self._pipe, args=(a, b), daemon=True).start()

    @staticmethod
    def _pipe(src: socket.socket, dst: socket.socket) -> None:
        try:
            while data := src.recv(65536):
                dst.sendall(data)
        except OSError:
            pass
        finally:
            for s in (src, dst):
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass

    def cut(self) -> None:
        self._open.clear()
        with self._lock:
            for conn in self._conns:
                try:
                    conn.shutdown(socket.SHUT_RDWR)
                    conn.close()
                except OSError:
                    pass
            self._conns.clear()

    def restore(self) -> None:
        self._open.set()

    def close(self) -> None:
        self.cut()
        self._server.close()
