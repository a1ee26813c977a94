"""The fit service called from a separate client process (plain rclpy, standard types only):
set ``program``, call fitter/fit_toolpath, receive the latched toolpath; a bad program answers
success=false with the reason and the next call still works; CL data in-band on cl_path."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "pipeline"))
from toolpaths import fan_document, spiral_document  # noqa: E402

from nurbs_cnc.io.toolpath_document import ToolpathDocument  # noqa: E402
from nurbs_cnc.ros import environment  # noqa: E402
from nurbs_cnc.ros.launch.processes import ProcessGroup  # noqa: E402

pytestmark = pytest.mark.ros

CLIENT = r'''
import json, sys, time
from nurbs_cnc.ros import environment          # confines DDS; the client itself is plain rclpy
rclpy = environment.init()
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from std_srvs.srv import Trigger

node = rclpy.create_node("fit_client")
latest = {}
qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
node.create_subscription(String, "/cnc/toolpath", lambda m: latest.update(text=m.data), qos)
set_params = node.create_client(SetParameters, "/cnc/fitter/set_parameters")
fit = node.create_client(Trigger, "/cnc/fitter/fit_toolpath")

def call(client, request):
    assert client.wait_for_service(timeout_sec=30.0), "service not available"
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=120.0)
    return future.result()

results = []
for program in sys.argv[1:]:
    value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=program)
    call(set_params, SetParameters.Request(parameters=[Parameter(name="program", value=value)]))
    before = latest.get("text")
    response = call(fit, Trigger.Request())
    text = None
    if response.success:
        deadline = time.monotonic() + 10.0
        while latest.get("text") in (None, before) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        text = latest.get("text")
    results.append({"program": program, "success": response.success, "message": response.message,
                    "toolpath": text})
# in-band CL data: a half circle as nav_msgs/Path (orientation z-axis = tool axis = +z)
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.0)
call(set_params, SetParameters.Request(parameters=[Parameter(name="tol_chord", value=value)]))
path = Path()
for i in range(40):
    pose = PoseStamped()
    t = 3.141592653589793 * i / 39
    import math
    pose.pose.position.x, pose.pose.position.y = 50 + 30 * math.cos(t), 50 + 30 * math.sin(t)
    pose.pose.orientation.w = 1.0
    path.poses.append(pose)
before = latest.get("text")
node.create_publisher(Path, "/cnc/cl_path", qos).publish(path)
deadline = time.monotonic() + 30.0
while latest.get("text") in (None, before) and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
results.append({"program": "cl_path", "toolpath": latest.get("text") if latest.get("text") != before else None})
print(json.dumps(results))
node.destroy_node()
rclpy.shutdown()
'''


def test_fit_service_from_another_process(tmp_path):
    spiral, fan = tmp_path / "spiral.json", tmp_path / "fan.json"
    spiral_document(turns=1.0, points=31).to_file(spiral)
    fan_document().to_file(fan)
    missing = tmp_path / "nope.csv"
    env = environment.child_environment()
    with ProcessGroup(tmp_path / "logs", env) as group:
        group.start_module("fitter", "nurbs_cnc.ros.nodes.fitter", ["-r", "__ns:=/cnc", "-p", "eps_mse:=1e-10"])
        out = subprocess.run([sys.executable, "-c", CLIENT, str(spiral), str(missing), str(fan)], env=env,
                             capture_output=True, text=True, timeout=180)
        assert out.returncode == 0, out.stderr[-2000:]
        assert group.processes[0].running()                      # the fitter kept serving
    good, bad, again, inband = json.loads(out.stdout.strip().splitlines()[-1])
    assert good["success"] and again["success"]
    report = json.loads(good["message"])
    assert report["source"]["id"] == "test-spiral-1.0" and report["five_axis"] and report["fcp_segments"] >= 1
    document = ToolpathDocument.from_json(good["toolpath"])
    assert document.feed_correction is not None and document.arc_length is not None
    assert abs(document.length - 136.94) < 0.05                  # one turn of Eq. 4.96: sqrt(475) * 2 pi
    assert not bad["success"] and "nope.csv" in bad["message"] and "is not a file or a built-in example" in bad["message"]
    assert ToolpathDocument.from_json(again["toolpath"]).source["id"] == "test-fan"
    circle = ToolpathDocument.from_json(inband["toolpath"])           # fitted from cl_path on receipt
    assert circle.source["id"] == "cl_path" and abs(circle.length - 30 * 3.141592653589793) < 0.05
