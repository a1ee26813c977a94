"""Supervision of the node processes of a run: start, watch, stop, leave nothing behind.

Children get the confined DDS environment of the run, their own session (a Ctrl-C in the
terminal reaches the launcher only, which then stops them in order) and a parent-death signal,
so that even a SIGKILLed launcher leaves no orphan node running. Stopping escalates: SIGINT
(rclpy shuts down cleanly, the recorder closes its bag), then SIGTERM, then SIGKILL.
"""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:  # runs in the child between fork and exec
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() == 1:  # the parent died before prctl took effect
        os._exit(1)


@dataclass
class ManagedProcess:
    name: str
    argv: Sequence[str]
    log_path: Path
    popen: subprocess.Popen | None = None
    stop_signal: str | None = field(default=None)  # the signal that finally ended it

    @property
    def pid(self) -> int | None:
        return self.popen.pid if self.popen else None

    def running(self) -> bool:
        return self.popen is not None and self.popen.poll() is None

    def returncode(self) -> int | None:
        return None if self.popen is None else self.popen.poll()

    def log_tail(self, lines: int = 20) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""


class ProcessGroup:
    """The processes of one run. Use as a context manager: exiting stops whatever still runs."""

    def __init__(self, log_dir: Path, env: dict[str, str]):
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = env
        self.processes: list[ManagedProcess] = []

    def start(self, name: str, argv: Sequence[str]) -> ManagedProcess:
        process = ManagedProcess(name, list(argv), self.log_dir / f"{name}.log")
        with open(process.log_path, "wb") as log:
            process.popen = subprocess.Popen(
                process.argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                env=self.env, start_new_session=True, preexec_fn=_die_with_parent,
            )
        self.processes.append(process)
        return process

    def start_module(self, name: str, module: str, ros_args: Sequence[str] = ()) -> ManagedProcess:
        """Start ``python -m module --ros-args ...`` with this interpreter."""
        argv = [sys.executable, "-m", module]
        if ros_args:
            argv += ["--ros-args", *ros_args]
        return self.start(name, argv)

    def dead(self) -> list[ManagedProcess]:
        """Processes that exited (for whatever reason) while they were expected to run."""
        return [p for p in self.processes if p.stop_signal is None and not p.running()]

    def stop(self, processes: Sequence[ManagedProcess] | None = None, grace: float = 8.0,
             term_grace: float = 3.0) -> None:
        """SIGINT, then SIGTERM after ``grace`` s, then SIGKILL after ``term_grace`` s more."""
        targets = [p for p in (processes or self.processes) if p.running()]
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, term_grace), (signal.SIGKILL, 5.0)):
            if not targets:
                return
            for p in targets:
                try:
                    os.kill(p.pid, sig)
                    p.stop_signal = signal.Signals(sig).name
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline and any(p.running() for p in targets):
                time.sleep(0.02)
            targets = [p for p in targets if p.running()]
        for p in self.processes:  # reap
            if p.popen is not None:
                try:
                    p.popen.wait(timeout=1.0)
                except subprocess.TimeoutExpired:
                    pass

    def __enter__(self) -> "ProcessGroup":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
