"""Fixtures for the bag tests: messages serialized by an independent CDR implementation
(rosbags), and a process manager for the ROS tests that never leaves an orphan."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from nurbs_cnc.ros import environment

HELPERS = Path(__file__).parent / "ros_helpers"


@pytest.fixture(scope="session")
def typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


class Cdr:
    """Messages serialized to CDR by rosbags (not by the code under test)."""

    def __init__(self, typestore):
        self.typestore = typestore

    def joint_state(self, k: int, names=("x", "y", "z", "a", "c")) -> bytes:
        """A sensor_msgs/msg/JointState numbered k."""
        types = self.typestore.types
        message = types["sensor_msgs/msg/JointState"](
            header=types["std_msgs/msg/Header"](
                stamp=types["builtin_interfaces/msg/Time"](sec=k // 1000, nanosec=(k % 1000) * 1000000),
                frame_id="machine"),
            name=list(names), position=np.arange(len(names), dtype=np.float64) + k,
            velocity=np.full(len(names), 0.25), effort=np.zeros(0))
        return bytes(self.typestore.serialize_cdr(message, "sensor_msgs/msg/JointState"))

    def string(self, text: str) -> bytes:
        message = self.typestore.types["std_msgs/msg/String"](data=text)
        return bytes(self.typestore.serialize_cdr(message, "std_msgs/msg/String"))


@pytest.fixture(scope="session")
def cdr(typestore):
    return Cdr(typestore)


class Processes:
    """Starts helper processes in this test's ROS domain; stops them all (SIGINT, then SIGKILL)."""

    def __init__(self):
        self.started: list[subprocess.Popen] = []
        self.env = environment.child_environment()

    def start(self, *argv, module: str | None = None, log: Path | None = None) -> subprocess.Popen:
        command = [sys.executable] + (["-m", module] if module else []) + [str(a) for a in argv]
        out = open(log, "wb") if log is not None else subprocess.DEVNULL
        process = subprocess.Popen(command, env=self.env, stdout=out, stderr=subprocess.STDOUT)
        self.started.append(process)
        return process

    def helper(self, name: str, *argv, log: Path | None = None) -> subprocess.Popen:
        return self.start(HELPERS / name, *argv, log=log)

    @staticmethod
    def stop(process: subprocess.Popen, sig=signal.SIGINT, timeout: float = 15.0) -> int:
        if process.poll() is None:
            process.send_signal(sig)
            try:
                process.wait(timeout)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        return process.returncode

    def close(self) -> None:
        for process in reversed(self.started):
            self.stop(process, timeout=5.0)


@pytest.fixture
def processes():
    manager = Processes()
    try:
        yield manager
    finally:
        manager.close()


@pytest.fixture
def wait_json():
    return wait_for_json


def wait_for_json(path: Path, timeout: float, process: subprocess.Popen | None = None) -> dict:
    """Wait until a helper wrote its JSON report (or died)."""
    deadline = time.monotonic() + timeout
    while not path.exists():
        if process is not None and process.poll() is not None and not path.exists():
            raise AssertionError(f"{process.args} exited with {process.returncode} before writing {path}")
        if time.monotonic() > deadline:
            raise AssertionError(f"{path} did not appear within {timeout} s")
        time.sleep(0.05)
    return json.loads(path.read_text())
