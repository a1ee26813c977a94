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
programs = sys.argv[1:]
inband = programs[:1] != ["--no-inband"]
for program in programs if inband else programs[1:]:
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
if not inband:
    print(json.dumps(results))
    node.destroy_node()
    rclpy.shutdown()
    sys.exit(0)
# in-band CL data: a half circle of 30 mm radius as nav_msgs/Path, in metres (REP 103; orientation
# z-axis = tool axis = +z)
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.0)
call(set_params, SetParameters.Request(parameters=[Parameter(name="tol_chord", value=value)]))
path = Path()
for i in range(40):
    pose = PoseStamped()
    t = 3.141592653589793 * i / 39
    import math
    pose.pose.position.x, pose.pose.position.y = 0.05 + 0.03 * math.cos(t), 0.05 + 0.03 * math.sin(t)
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


def _fit_with(tmp_path, name, program, *params):
    env = environment.child_environment()
    with ProcessGroup(tmp_path / f"logs-{name}", env) as group:
        group.start_module("fitter", "nurbs_cnc.ros.nodes.fitter",
                           ["-r", "__ns:=/cnc", "-p", "eps_mse:=1e-10"] + [a for p in params for a in ("-p", p)])
        out = subprocess.run([sys.executable, "-c", CLIENT, "--no-inband", str(program), str(program)], env=env,
                             capture_output=True, text=True, timeout=180)
        assert out.returncode == 0, out.stderr[-2000:]
        assert group.processes[0].running()
    return json.loads(out.stdout.strip().splitlines()[-1])[:2]


def test_fit_constraints_from_parameters(tmp_path):
    """``constraints`` and ``end_tangent`` reach the fit: a bad spec answers success=false with
    the spec and the accepted forms (twice: the node keeps serving); end_tangent holds C'(u_m)."""
    import numpy as np

    from nurbs_cnc.examples import fan

    csv = tmp_path / "fan.csv"
    csv.write_text(fan.build())
    for response in _fit_with(tmp_path, "bad", csv, "constraints:=bogus:1"):
        assert not response["success"]
        assert "constraint 'bogus:1': expected point:K[:x,y,z], tangent:K:dx,dy,dz" in response["message"]
    good, _ = _fit_with(tmp_path, "good", csv, "degree:=5", "alpha:=1e-13", "tol_chord:=0.0", "end_tangent:=true",
                        "constraints:=tangent:44:0,1,0")
    assert good["success"], good["message"]
    curve = ToolpathDocument.from_json(good["toolpath"]).spline().tool_tip
    q = fan.positions()
    chords = np.linalg.norm(np.diff(q, axis=0), axis=1)
    u = np.r_[0.0, np.cumsum(chords)] / chords.sum()
    expected = [np.polyval(np.polyder(np.polyfit(u[-7:], q[-7:, i], 3)), 1.0) for i in range(3)]
    np.testing.assert_allclose(curve(np.array([1.0]), 1)[0], expected, rtol=1e-9, atol=1e-6)
    tangent = curve(np.array([u[44]]), 1)[0]
    assert abs(tangent[0]) < 1e-9 * np.linalg.norm(tangent)                 # tangent:44:0,1,0 (the pivot)


def test_a_cl_example_is_fitted_with_the_node_parameters_like_any_cl_file(tmp_path):
    """``program: fan`` (the CL example) fits as ``nurbs-cnc fit`` and ``simulate`` fit it: with the
    node's fit parameters, whose defaults are FitOptions' (the committed ``fan_fit``); a parameter
    set at launch changes that fit. No example ships settings of its own any more."""
    from nurbs_cnc.examples import fan_fit

    shipped = fan_fit.document()
    for response in _fit_with(tmp_path, "own", "fan"):
        assert response["success"], response["message"]
        report = json.loads(response["message"])
        assert (report["degree"], report["control_points"]) == (3, shipped.spline().tool_tip.n_control_points)
        assert abs(report["length_mm"] - shipped.length) < 1e-6
    looser, _ = _fit_with(tmp_path, "looser", "fan", "tol_position:=0.1")
    assert looser["success"], looser["message"]
    assert json.loads(looser["message"])["control_points"] < shipped.spline().tool_tip.n_control_points
    quintic, _ = _fit_with(tmp_path, "quintic", "fan", "degree:=5")
    assert quintic["success"] and json.loads(quintic["message"])["degree"] == 5
