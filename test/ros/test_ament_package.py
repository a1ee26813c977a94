"""The package as a ROS user builds it: colcon (colcon-core + colcon-ros from PyPI) identifies it as
an ament_python package, builds it into an install space with the ament index resource and the
ament_prefix_path hook, and after sourcing that install's setup.sh ament_index_python finds it and
its executables run from ``install/nurbs_cnc/lib/nurbs_cnc/`` (issue 15, item 1)."""
from __future__ import annotations

import os
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from nurbs_cnc.ros import environment

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
PACKAGE_FILES = ("package.xml", "setup.py", "setup.cfg", "resource", "nurbs_cnc", "config")


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """A colcon workspace holding a copy of the package, built once for this module."""
    base = tmp_path_factory.mktemp("colcon_ws")
    source = base / "src" / "nurbs_cnc"
    source.mkdir(parents=True)
    for name in PACKAGE_FILES:
        origin = ROOT / name
        if origin.is_dir():
            shutil.copytree(origin, source / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(origin, source / name)
    colcon = Path(sys.executable).with_name("colcon")
    result = subprocess.run([str(colcon), "--log-base", "log", "build", "--base-paths", "src",
                             "--event-handlers", "console_direct-"],
                            cwd=base, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "Failed to parse ROS package manifest" not in result.stderr, result.stderr
    return base


def _sourced(workspace: Path, command: str, **kwargs) -> subprocess.CompletedProcess | subprocess.Popen:
    """Run ``command`` in bash after sourcing the install's setup.sh, in this test's DDS setup."""
    script = f". {shlex.quote(str(workspace / 'install' / 'setup.sh'))} && {command}"
    env = environment.child_environment()
    env.pop("AMENT_PREFIX_PATH", None)                 # only what setup.sh puts there
    if kwargs.pop("background", False):
        return subprocess.Popen(["bash", "-c", script], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                start_new_session=True, **kwargs)
    return subprocess.run(["bash", "-c", script], env=env, capture_output=True, text=True, timeout=120, **kwargs)


def test_colcon_identifies_an_ament_python_package():
    from catkin_pkg.package import parse_package
    from colcon_core.package_identification import get_package_identification_extensions, identify

    descriptor = identify(get_package_identification_extensions(), str(ROOT))
    assert descriptor is not None and descriptor.type == "ros.ament_python", descriptor
    assert descriptor.name == "nurbs_cnc"
    manifest = parse_package(str(ROOT))               # validates it as rosdep and bloom do
    runs = {d.name for d in manifest.exec_depends}
    # every ROS package the code imports is declared (message packages, rclpy, the index)
    for name in ("rclpy", "ament_index_python", "builtin_interfaces", "rcl_interfaces", "std_msgs", "std_srvs",
                 "geometry_msgs", "nav_msgs", "sensor_msgs", "trajectory_msgs", "rosgraph_msgs", "diagnostic_msgs",
                 "python3-numpy", "python3-scipy", "python3-yaml", "python3-psutil"):
        assert name in runs, f"package.xml does not declare {name}"


def test_the_install_space_holds_the_index_resource_the_hooks_and_the_executables(workspace):
    prefix = workspace / "install" / "nurbs_cnc"
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / "nurbs_cnc").is_file()
    hooks = {p.name for p in (prefix / "share" / "nurbs_cnc" / "hook").iterdir()}
    assert {"ament_prefix_path.dsv", "ament_prefix_path.sh", "pythonpath.dsv"} <= hooks, hooks
    assert (prefix / "share" / "nurbs_cnc" / "package.xml").is_file()
    assert (prefix / "share" / "nurbs_cnc" / "config" / "machines" / "five_axis_trt.yaml").is_file()
    for name in ("fitter", "feed_scheduler", "interpolator", "inverse_kinematics", "servo_controller",
                 "drive_plant", "bag_recorder", "nurbs-cnc"):
        assert os.access(prefix / "lib" / "nurbs_cnc" / name, os.X_OK), name


def test_ament_index_resolves_the_sourced_install_and_its_own_config(workspace):
    prefix = workspace / "install" / "nurbs_cnc"
    probe = ("from ament_index_python.packages import get_package_prefix, get_package_share_directory\n"
             "import nurbs_cnc, nurbs_cnc.resources as r\n"
             "print(get_package_prefix('nurbs_cnc'))\nprint(get_package_share_directory('nurbs_cnc'))\n"
             "print(nurbs_cnc.__file__)\nprint(r.config_dir())\n")
    result = _sourced(workspace, f"{shlex.quote(sys.executable)} -c {shlex.quote(probe)}", cwd=workspace)
    assert result.returncode == 0, result.stderr
    found_prefix, share, module, config = result.stdout.split()
    assert Path(found_prefix) == prefix
    assert Path(share) == prefix / "share" / "nurbs_cnc"
    assert Path(module).is_relative_to(prefix), "the sourced install's copy must be imported, not the checkout"
    assert Path(config) == prefix / "share" / "nurbs_cnc" / "config"
    # the CLI runs from the install space too
    cli = _sourced(workspace, f"{shlex.quote(str(prefix / 'lib' / 'nurbs_cnc' / 'nurbs-cnc'))} example --list",
                   cwd=workspace)
    assert cli.returncode == 0 and "spiral" in cli.stdout, cli.stdout + cli.stderr


def test_a_node_runs_from_the_install_space_and_stops_on_sigint(workspace):
    from nurbs_cnc.ros.launch.run import _Client

    executable = workspace / "install" / "nurbs_cnc" / "lib" / "nurbs_cnc" / "fitter"
    node = _sourced(workspace, f"exec {shlex.quote(str(executable))} --ros-args -r __ns:=/cnc", background=True,
                    cwd=workspace)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(node.stdout), daemon=True)
    reader.start()
    client = _Client(int(os.environ["ROS_DOMAIN_ID"]))
    try:
        deadline = time.monotonic() + 60.0
        # in the graph and past its start-up (the machine loaded, "spinning" logged): on a loaded
        # machine the node joins the graph seconds before it spins
        while "fitter" not in client.node_names() or not any("spinning" in line for line in list(lines)):
            assert node.poll() is None, "".join(lines)
            assert time.monotonic() < deadline, "the installed fitter did not start spinning: " + "".join(lines)
            client.spin(0.1)
        os.killpg(node.pid, signal.SIGINT)
        code = node.wait(timeout=30)
    finally:
        client.close()
        if node.poll() is None:
            os.killpg(node.pid, signal.SIGKILL)
            node.wait()
    reader.join(timeout=10)
    output = "".join(lines)
    assert code == 0, output
    assert "spinning" in output, output
