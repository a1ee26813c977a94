"""Node parameters as ROS users expect them, on real node processes (issue 15, item 4):

* integers for float parameters: ``fitter -p alpha:=0``, ``feed_scheduler -p v_max:=200``,
  ``bag_recorder -p chunk_interval:=1`` start
  (rclpy alone dies with InvalidParameterTypeException) and hold DOUBLE values; ``ros2 param
  set`` with an integer works too, and so does an integer in a params file;
* start-up-only parameters are read-only: ``controller:=pid`` on a running servo is refused, not
  answered with success while nothing changes;
* a live one takes effect: a new v_max re-plans the last toolpath;
* every refusal is one clear line and the node keeps serving; a bad start-up value ends the node
  with exit code 2 and a message naming the parameter, no traceback.

The client is plain rclpy in its own process, started through the environment module."""
from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from nurbs_cnc.ros import environment
from nurbs_cnc.ros.launch.processes import ProcessGroup

pytestmark = pytest.mark.ros

CLIENT = r'''
import json, sys, time
from nurbs_cnc.ros import environment
rclpy = environment.init()
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from nurbs_cnc.examples import build

node = rclpy.create_node("parameter_client")
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
profiles = []
node.create_subscription(String, "/cnc/feed_profile", lambda m: profiles.append(json.loads(m.data)), LATCHED)

def call(service_type, name, request):
    client = node.create_client(service_type, name)
    assert client.wait_for_service(timeout_sec=60.0), name
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=60.0)
    return future.result()

def value(kind, v):
    field = {ParameterType.PARAMETER_INTEGER: "integer_value", ParameterType.PARAMETER_DOUBLE: "double_value",
             ParameterType.PARAMETER_STRING: "string_value", ParameterType.PARAMETER_BOOL: "bool_value"}[kind]
    return ParameterValue(type=kind, **{field: v})

def get(node_name, names):
    response = call(GetParameters, f"/cnc/{node_name}/get_parameters", GetParameters.Request(names=names))
    out = {}
    for name, v in zip(names, response.values):
        out[name] = [v.type, v.double_value if v.type == ParameterType.PARAMETER_DOUBLE else
                     v.integer_value if v.type == ParameterType.PARAMETER_INTEGER else v.string_value]
    return out

def set_(node_name, name, kind, v):
    request = SetParameters.Request(parameters=[Parameter(name=name, value=value(kind, v))])
    result = call(SetParameters, f"/cnc/{node_name}/set_parameters", request).results[0]
    return [result.successful, result.reason]

def describe(node_name, name):
    d = call(DescribeParameters, f"/cnc/{node_name}/describe_parameters", DescribeParameters.Request(names=[name]))
    d = d.descriptors[0]
    return {"read_only": d.read_only, "type": d.type, "description": d.description,
            "range": [[r.from_value, r.to_value] for r in d.floating_point_range],
            "constraints": d.additional_constraints}

def wait(predicate, seconds=60.0):
    deadline = time.monotonic() + seconds
    while not predicate() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    return predicate()

I, D, S = ParameterType.PARAMETER_INTEGER, ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_STRING
out = {"started": {**get("fitter", ["alpha", "tol_chord", "degree"]),
                   **{"scheduler." + k: v for k, v in get("feed_scheduler", ["v_max", "a_max", "j_max"]).items()}}}
out["set_int_for_float"] = set_("feed_scheduler", "chord_error", I, 0)
out["after_int"] = get("feed_scheduler", ["chord_error"])
out["set_negative"] = set_("feed_scheduler", "v_max", D, -5.0)
out["set_string_for_float"] = set_("feed_scheduler", "v_max", S, "fast")
out["set_bad_choice"] = set_("feed_scheduler", "profile", S, "bumpy")
out["set_controller"] = set_("servo_x", "controller", S, "pid")
out["set_machine"] = set_("servo_x", "machine", S, "xy_table")
out["servo_controller"] = get("servo_x", ["controller"])
out["describe_controller"] = describe("servo_x", "controller")
out["describe_v_max"] = describe("feed_scheduler", "v_max")
out["plant_from_file"] = get("drive_plant", ["watchdog_timeout", "report_period"])
# a live setting re-plans: the last toolpath's profile again, under the new limit
toolpath = node.create_publisher(String, "/cnc/toolpath", LATCHED)
toolpath.publish(String(data=build("fan_toolpath").to_json()))
out["first_profile"] = wait(lambda: len(profiles) >= 1)
out["set_v_max"] = set_("feed_scheduler", "v_max", I, 100)
out["second_profile"] = wait(lambda: len(profiles) >= 2)
out["limits"] = [p["limits"]["V_max"] for p in profiles]
out["after_v_max"] = get("feed_scheduler", ["v_max"])
print(json.dumps(out))
node.destroy_node()
rclpy.shutdown()
'''


def test_parameters_from_integers_read_only_refusals_and_live_changes(tmp_path):
    params = tmp_path / "plant.yaml"
    params.write_text("/cnc/drive_plant:\n  ros__parameters:\n    watchdog_timeout: 2\n    report_period: 1\n")
    env = environment.child_environment()
    with ProcessGroup(tmp_path / "logs", env) as group:
        group.start_module("fitter", "nurbs_cnc.ros.nodes.fitter",
                           ["-r", "__ns:=/cnc", "-p", "alpha:=0", "-p", "tol_chord:=0", "-p", "degree:=3"])
        group.start_module("feed_scheduler", "nurbs_cnc.ros.nodes.feed_scheduler",
                           ["-r", "__ns:=/cnc", "-p", "machine:=xy_table", "-p", "v_max:=200", "-p", "a_max:=4905",
                            "-p", "j_max:=50000"])
        group.start_module("servo_x", "nurbs_cnc.ros.nodes.servo_controller",
                           ["-r", "__ns:=/cnc", "-r", "__node:=servo_x", "-p", "axis:=x", "-p", "machine:=xy_table"])
        group.start_module("drive_plant", "nurbs_cnc.ros.nodes.drive_plant",
                           ["-r", "__ns:=/cnc", "-p", "machine:=xy_table", "--params-file", str(params)])
        group.start_module("bag_recorder", "nurbs_cnc.ros.nodes.bag_recorder",
                           ["-p", f"output:={tmp_path / 'bag'}", "-p", "topics:=[/cnc/run_state]",
                            "-p", "chunk_interval:=1", "-p", "batch_period:=0"])
        out = subprocess.run([sys.executable, "-c", CLIENT], env=env, capture_output=True, text=True, timeout=240)
        assert out.returncode == 0, out.stderr[-3000:] + "\n".join(p.log_tail(20) for p in group.processes)
        assert all(p.running() for p in group.processes), "\n".join(p.log_tail(20) for p in group.processes)
        recorder = group.processes[-1]          # its loop serves no parameter services: its log says it runs
        assert "recording to" in recorder.log_path.read_text()
        logs = "\n".join(p.log_path.read_text() for p in group.processes)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    DOUBLE, INTEGER = 3, 2
    assert r["started"]["alpha"] == [DOUBLE, 0.0] and r["started"]["tol_chord"] == [DOUBLE, 0.0]
    assert r["started"]["degree"] == [INTEGER, 3]
    assert r["started"]["scheduler.v_max"] == [DOUBLE, 200.0] and r["started"]["scheduler.j_max"] == [DOUBLE, 5e4]
    assert r["plant_from_file"] == {"watchdog_timeout": [DOUBLE, 2.0], "report_period": [DOUBLE, 1.0]}
    assert r["set_int_for_float"] == [True, ""] and r["after_int"]["chord_error"] == [DOUBLE, 0.0]
    ok, reason = r["set_negative"]
    assert not ok and "v_max" in reason and "-5" in reason
    ok, reason = r["set_string_for_float"]
    assert not ok and "type" in reason.lower()
    ok, reason = r["set_bad_choice"]
    assert not ok and reason.startswith("parameter profile must be one of limited-jerk, smooth, got 'bumpy'")
    for key in ("set_controller", "set_machine"):
        ok, reason = r[key]
        assert not ok and "read-only" in reason, reason
    assert r["servo_controller"]["controller"][1] == ""                   # unchanged
    assert r["describe_controller"]["read_only"] and "start-up only" in r["describe_controller"]["description"]
    assert "pid" in r["describe_controller"]["constraints"]
    assert not r["describe_v_max"]["read_only"] and r["describe_v_max"]["range"][0][0] == 0.0
    assert "integers are accepted" in r["describe_v_max"]["constraints"]
    assert r["first_profile"] and r["set_v_max"] == [True, ""] and r["second_profile"]
    assert r["limits"][:2] == [200.0, 100.0] and r["after_v_max"]["v_max"] == [DOUBLE, 100.0]
    assert "Traceback" not in logs


@pytest.mark.parametrize("argument, message", [
    ("v_max:=-5", "parameter v_max must be a finite number > 0 [mm/s], got -5.0"),
    ("v_max:=fast", "parameter v_max must be a double (a finite number > 0 [mm/s]), got 'fast'"),
    ("profile:=bumpy", "parameter profile must be one of limited-jerk, smooth, got 'bumpy'"),
    ("machine:=mill", "unknown machine 'mill'"),
])
def test_a_bad_start_up_value_is_one_line_and_exit_code_2(tmp_path, argument, message):
    env = environment.child_environment()
    with ProcessGroup(tmp_path / "logs", env) as group:
        process = group.start_module("feed_scheduler", "nurbs_cnc.ros.nodes.feed_scheduler",
                                     ["-r", "__ns:=/cnc", "-p", argument])
        deadline = time.monotonic() + 60.0
        while process.running() and time.monotonic() < deadline:
            time.sleep(0.05)
        code = process.returncode()
        log = process.log_path.read_text()
    assert code == 2, log
    assert message in log and "Traceback" not in log
    assert [line for line in log.splitlines() if "error" in line.lower()] == [
        line for line in log.splitlines() if line.startswith("feed_scheduler: error:")]
