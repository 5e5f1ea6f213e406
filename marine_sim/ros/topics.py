"""Every topic the two nodes publish and subscribe: one record each, read by the node code
that creates the publishers and subscriptions, and by docs/reference.md (``make reference``).

ROS-free at import: a record names its message type as ``package/Message`` and its QoS by a
key of :data:`QOS`; :func:`msg_class` and :func:`qos_profile` turn them into rclpy objects
when a node is built.  ``frame`` is the header's ``frame_id`` as a template over the
:class:`~marine_sim.frames.FrameSet` ids (``{world}``, ``{body}``, ``{imu}``, ``{depth}``,
``{dvl}`` = ``frames.link("dvl")`` ...); test/ros/test_reference.py checks it against the
message packers.  ``rate`` names the parameter that sets how often it is published ("" =
once, or on receipt); ``when`` the condition for it to exist ("" = always): a sensor the
vehicle carries, ``fins`` (the vehicle has fins), ``clock`` (``publish_clock``), ``waves``
(the run's sea has waves),
``per_thruster`` (allocator parameter).  A ``{name}`` in a topic name is one topic per
thruster or fin, in vehicle-file order.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Topic:
    key: str                 # the node code's name for it
    name: str                # relative names take the node's namespace
    type: str                # package/Message
    qos: str                 # a key of QOS
    description: str
    rate: str = ""           # the parameter that sets its rate; "" = once / on receipt
    frame: str = ""          # header.frame_id template ("" = no header frame)
    when: str = ""           # "" = always, else the condition (see the module docstring)


#: QoS keys -> what they are (the profiles: :func:`qos_profile`).
QOS = {
    "default": "reliable, volatile, keep last 10",
    "sensor": "`sensor_qos`: sensor_data (best effort, keep last 5) | reliable (keep last 10)",
    "command": "`command_qos`: reliable | best_effort, keep last 10",
    "best_effort": "best effort, keep last 10 (matches reliable and best-effort publishers)",
    "tf": "reliable, volatile, keep last 100 (tf2_ros TransformBroadcaster's default)",
    "latched": "reliable, transient local, keep last 1 (late joiners get it)",
}

#: The simulator's runner-tick publishers (marine_sim.ros.publishing), in creation order.
SIMULATOR_TICK = (
    Topic("odom", "odom", "nav_msgs/Odometry", "default",
          "ground truth by default: pose in the world frame, twist in the body frame",
          "odometry.rate", "{world}, child {body}"),
    Topic("imu", "imu/data", "sensor_msgs/Imu", "sensor",
          "REP-145 (+9.81 m/s² up at rest), noise + bias random walk, covariances filled",
          "imu.rate", "{imu}"),
    Topic("pressure", "pressure", "sensor_msgs/FluidPressure", "sensor",
          "absolute [Pa]: atmosphere + ρ g depth", "depth.rate", "{depth}"),
    Topic("depth", "depth", "geometry_msgs/PoseWithCovarianceStamped", "sensor",
          "z only (robot_localization style)", "depth.rate", "{world}"),
    Topic("thrusters", "thrusters/state", "sensor_msgs/JointState", "default",
          "per thruster: velocity = propeller speed [rad/s], effort = thrust [N]",
          "odometry.rate"),
    Topic("diagnostics", "/diagnostics", "diagnostic_msgs/DiagnosticArray", "default",
          "command ages, saturation, commands clamped to a limit (per thruster), the "
          "built-in allocation's saturation, timing, rejected messages, lockstep counts, "
          "backend health and what the hardware reports, autopilot link counters",
          "diagnostics_rate"),
    Topic("fins", "fins/state", "sensor_msgs/JointState", "default",
          "per fin: position = deflection [rad]", "odometry.rate", when="fins"),
    Topic("clock", "/clock", "rosgraph_msgs/Clock", "default", "sim time", "clock_rate",
          when="clock"),
    Topic("wave_elevation", "wave_elevation", "geometry_msgs/PointStamped", "default",
          "the sea surface above the vehicle: its horizontal position and the wave elevation "
          "η (z = η [m] in odom, −η in odom_ned), the same sample as odom", "odometry.rate",
          "{world}", "waves"),
    Topic("dvl", "dvl/twist", "geometry_msgs/TwistWithCovarianceStamped", "sensor",
          "bottom-track velocity", "dvl.rate", "{dvl}", "dvl"),
    Topic("dvl_altitude", "dvl/altitude", "sensor_msgs/Range", "sensor",
          "altitude [m] from the four beams, stamped like the twist (+inf without bottom "
          "lock)", "dvl.rate", "{dvl}", "dvl"),
    Topic("altimeter", "altimeter", "sensor_msgs/Range", "sensor",
          "range to the seabed [m] (REP-117 ±inf)", "altimeter.rate", "{altimeter}",
          "altimeter"),
    Topic("gnss", "gnss/fix", "sensor_msgs/NavSatFix", "sensor",
          "fix only while the antenna is above water (NO_FIX submerged)", "gnss.rate",
          "{gnss}", "gnss"),
    Topic("gnss_velocity", "gnss/velocity", "geometry_msgs/TwistWithCovarianceStamped",
          "sensor", "velocity over ground in the world frame's axes, only with a fix",
          "gnss.rate", "{world}", "gnss"),
    Topic("magnetometer", "magnetometer", "sensor_msgs/MagneticField", "sensor",
          "Earth field + hard-iron bias [T]", "magnetometer.rate", "{magnetometer}",
          "magnetometer"),
)

#: The simulator's TF and robot description (marine_sim.ros.tf).
SIMULATOR_TF = (
    Topic("tf", "/tf", "tf2_msgs/TFMessage", "tf",
          "world -> body, the same sample as odom (needs tf2_msgs)", "odometry.rate",
          "{world}, child {body}"),
    Topic("tf_static", "/tf_static", "tf2_msgs/TFMessage", "latched",
          "body -> every sensor, thruster and fin frame, once (needs tf2_msgs)", "",
          "{body}, children the part frames"),
    Topic("description", "robot_description", "std_msgs/String", "latched",
          "URDF from the vehicle file, once"),
)

#: The simulator's command inputs (marine_sim.ros.subscriptions), in creation order.
SIMULATOR_INPUTS = (
    Topic("thrusters", "thrusters/cmd", "std_msgs/Float64MultiArray", "command",
          "one value per thruster, vehicle-file order, unit per `command_mode`"),
    Topic("fins", "fins/cmd", "std_msgs/Float64MultiArray", "command",
          "one deflection [rad] per fin", when="fins"),
    Topic("wrench", "cmd_wrench", "geometry_msgs/WrenchStamped", "command",
          "body wrench [N, N m] through the built-in allocator",
          frame="'' (the convention's body frame), {body_flu} (FLU) or {body_frd} (FRD)"),
    Topic("thruster", "thrusters/{name}/cmd", "std_msgs/Float64", "command",
          "one thruster, unit per `command_mode`"),
    Topic("fin", "fins/{name}/cmd", "std_msgs/Float64", "command", "one fin [rad]",
          when="fins"),
)

#: The allocator node (marine_sim.ros.allocator_node).
ALLOCATOR_OUTPUTS = (
    Topic("thrusters", "thrusters/cmd", "std_msgs/Float64MultiArray", "default",
          "one value per thruster, vehicle-file order, unit per `command_mode`; one per "
          "accepted cmd_wrench"),
    Topic("fins", "fins/cmd", "std_msgs/Float64MultiArray", "default",
          "one deflection [rad] per fin", when="fins"),
    Topic("thruster", "thrusters/{name}/cmd", "std_msgs/Float64", "default",
          "one thruster", when="per_thruster"),
    Topic("diagnostics", "/diagnostics", "diagnostic_msgs/DiagnosticArray", "default",
          "allocations, saturation of the latest (actuators at a limit, fraction of the "
          "wanted wrench met, unachieved part), rejected wrenches", "diagnostics_rate"),
)
ALLOCATOR_INPUTS = (
    Topic("wrench", "cmd_wrench", "geometry_msgs/WrenchStamped", "command",
          "body wrench [N, N m] to allocate",
          frame="'' (the convention's body frame), {body_flu} (FLU) or {body_frd} (FRD)"),
    Topic("odom", "odom", "nav_msgs/Odometry", "best_effort",
          "surge speed for the propellers' advance speed and the fins' authority"),
)


def by_key(topics) -> dict[str, Topic]:
    return {t.key: t for t in topics}


def msg_class(type_name: str):
    """``sensor_msgs/Imu`` -> the rclpy message class (imports the package)."""
    from importlib import import_module

    package, _, name = type_name.partition("/")
    return getattr(import_module(f"{package}.msg"), name)


def qos_profile(key: str, sensor_qos: str = "sensor_data", command_qos: str = "reliable"):
    """The rclpy QoS of a :data:`QOS` key (an int depth where rclpy takes one)."""
    from rclpy.qos import (DurabilityPolicy, QoSProfile, ReliabilityPolicy,
                           qos_profile_sensor_data)

    if key == "default":
        return 10
    if key == "tf":
        return 100
    if key == "sensor":
        return qos_profile_sensor_data if sensor_qos == "sensor_data" else QoSProfile(depth=10)
    if key in ("command", "best_effort"):
        reliable = key == "command" and command_qos == "reliable"
        return QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE if reliable
                          else ReliabilityPolicy.BEST_EFFORT)
    if key == "latched":
        return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
    raise KeyError(f"no QoS `{key}`; one of {', '.join(QOS)}")


def create_publishers(node, topics, present, **qos) -> dict:
    """{key: publisher} for the records whose ``when`` is "" or in ``present``, in order;
    ``qos``: :func:`qos_profile`'s keywords."""
    return {t.key: node.create_publisher(msg_class(t.type), t.name, qos_profile(t.qos, **qos))
            for t in topics if not t.when or t.when in present}
