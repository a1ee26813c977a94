"""What the nurbs_cnc nodes share: topic names, the run-state protocol, run parameters, main().

Run state (``run_state``, std_msgs/String JSON, latched): every publisher (interpolator,
drive_plant) keeps its last state for late joiners::

    {"node": "interpolator", "state": "idle" | "ready" | "running" | "done", "run": r, "steps": N, ...}
    {"node": "drive_plant", "state": "idle" | "armed" | "running" | "done" | "estop", "run": r,
     "steps": N, "k": k, "reason": "...", ...}

``run`` counts cycle starts, so stages reset for a new run and ignore stale samples.
"""
from __future__ import annotations

import json
import sys

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from nurbs_cnc.ros.params import Param
from nurbs_cnc.ros.spin import EXECUTORS

TOOLPATH = "toolpath"
TOOLPATH_PATH = "toolpath_path"
CL_PATH = "cl_path"
FEED_PROFILE = "feed_profile"
TOOL_REFERENCE = "tool_reference"
AXIS_REFERENCE = "axis_reference"
AXIS_EFFORT = "axis_effort"
JOINT_STATES = "joint_states"
TOOL_STATE = "tool_state"
RUN_STATE = "run_state"
ROBOT_DESCRIPTION = "robot_description"
CLOCK = "/clock"

# Several latched publishers share run_state: a subscriber keeps more than one.
RUN_STATE_SUBSCRIPTION = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                                    reliability=ReliabilityPolicy.RELIABLE,
                                    durability=DurabilityPolicy.TRANSIENT_LOCAL)

MACHINE = Param("machine", "five_axis_trt", "machine name (config/machines/NAME.yaml) or YAML path")
BRANCH = Param("branch", "auto", "A/C inverse-kinematics branch", choices=("auto", "positive", "negative"))
CHECK_STROKES = Param("check_strokes", True, "stroke violations of the axis references are errors")
SETTLE_TIME = Param("settle_time", 0.2, "seconds the end pose is held after the feed profile [s]", 0.0, 60.0)
EXECUTOR = Param("executor", "auto", "executor of the node's process: auto = rclpy's EventsExecutor, "
                 "single = its SingleThreadedExecutor (see nurbs_cnc.ros.spin)",
                 choices=EXECUTORS)


def state_message(node: str, state: str, **fields) -> str:
    return json.dumps({"node": node, "state": state, **fields}, default=str)


def parse_state(text: str) -> dict:
    try:
        data = json.loads(text)
    except ValueError:
        return {}
    return data if isinstance(data, dict) else {}


def node_main(factory, argv=None) -> int:
    """Start rclpy through the environment module, build the node, spin until SIGINT/SIGTERM."""
    from nurbs_cnc.core.errors import NurbsCncError
    from nurbs_cnc.ros import environment
    from nurbs_cnc.ros.spin import resolve, spin

    argv = sys.argv if argv is None else argv
    name = getattr(factory, "__name__", "node")
    try:
        rclpy = environment.init(args=argv)
    except NurbsCncError as error:                  # e.g. a ROS_DOMAIN_ID out of range
        print(f"{name}: error: {error}", file=sys.stderr)
        return 2
    try:
        node = factory()
    except (NurbsCncError, ValueError) as error:
        print(f"{name}: error: {error}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    kind = resolve(node.get_parameter("executor").value if node.has_parameter("executor") else "auto")
    # rclpy's first log call scans every loaded module (inspect.getmodule, ~30 ms); done here it
    # does not fall into a run's first second
    node.get_logger().info(f"spinning ({kind} executor)")
    spin([node], kind=kind)
    return 0


# Run settings as parameters (names of nurbs_cnc.pipeline.params_file.PARAMETER_KEYS); a node
# declares the ones it uses. "" / 0.0 mean "unset" where the RunConfig field is optional.
RUN_PARAMS = {
    "machine": MACHINE,
    "branch": BRANCH,
    "check_strokes": CHECK_STROKES,
    "settle_time": SETTLE_TIME,
    "controller": Param("controller", "", "controller type ('' = the machine's default)",
                        choices=("", "pid", "lead_lag", "loop_shaping", "pole_placement", "sliding_mode")),
    "feedforward": Param("feedforward", "", "inverse-plant feedforward ('' = the machine's setting)",
                         choices=("", "none", "velocity", "acceleration", "velocity_acceleration")),
    "v_max": Param("v_max", 200.0, "feed limit V_max [mm/s]", 1e-6, 1e6),
    "a_max": Param("a_max", 1000.0, "tangential acceleration limit A_max [mm/s^2]", 1e-6, 1e9),
    "j_max": Param("j_max", 1.0e4, "tangential jerk limit J_max [mm/s^3]", 1e-6, 1e12),
    "chord_error": Param("chord_error", 0.0, "chord error limit ER [mm] (0 = none)", 0.0, 100.0),
    "k_star": Param("k_star", 0.0, "curvature rule k* [1/mm] (Eq. 4.69; 0 = none)", 0.0, 1e6),
    "profile": Param("profile", "limited-jerk", "feed transition shape", choices=("limited-jerk", "smooth")),
    "thesis_curve": Param("thesis_curve", False, "the thesis' constraint curve alone (transitions at A_max, J_max)"),
    "quantize": Param("quantize", True, "encoder quantization of the simulated drives"),
}


def run_params(*names: str) -> tuple:
    return tuple(RUN_PARAMS[n] for n in names)


def run_config(values: dict):
    """RunConfig from declared parameter values."""
    from nurbs_cnc.pipeline.config import RunConfig
    from nurbs_cnc.pipeline.params_file import run_parameters

    return RunConfig(**run_parameters(values))


def digest(text: str) -> str:
    """Identity of a document on the wire (pairs a feed profile with its toolpath)."""
    import hashlib

    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
