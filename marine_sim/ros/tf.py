"""TF and the robot description of the simulated vehicle.

* ``/tf``: world -> body (``odom`` -> ``base_link`` for enu, ``odom_ned`` -> ``base_link_frd``
  for ned, with the frame prefix), one ``tf2_msgs/TFMessage`` per odometry sample, from the
  same state as ``odom``.
* ``/tf_static`` (reliable, transient local, depth 1, as tf2's StaticTransformBroadcaster):
  body -> every mounted part of ``marine_sim.vehicle.urdf.mounted_parts`` (sensors at
  their vehicle-file mounting, thrusters with x along the thrust, fins), all in one message.
* ``robot_description`` (std_msgs/String, reliable, transient local, depth 1, as
  robot_state_publisher): the URDF of :func:`marine_sim.vehicle.urdf.urdf_for_vehicle`.

``tf2_msgs`` is not among the PyPI ROS 2 wheels: ``tools/build_ros_messages.sh`` builds it into
the venv; a ROS 2 install has its own.  :func:`available` tells whether it imports; without it
the node runs without TF (the robot description needs only std_msgs).

Frame conversions are ``marine_sim.frames``' (through the FrameSet and robot_description).
:func:`make_tf` is what a simulator node (or a world's vehicle node) plugs in: both
publishers, their first messages, and their topics in the recording.
"""
from __future__ import annotations

from marine_sim.frames import FrameSet
from marine_sim.vehicle.urdf import (mount_quat_out, mounted_parts, part_frame_id,
                                          urdf_for_vehicle)
from marine_sim.ros.messages import stamp
from marine_sim.ros.topics import SIMULATOR_TF, by_key, msg_class, qos_profile

_T = by_key(SIMULATOR_TF)   # names, types, QoS: the table docs/reference.md lists
TF_TOPIC = _T["tf"].name
TF_STATIC_TOPIC = _T["tf_static"].name
DESCRIPTION_TOPIC = _T["description"].name


def available() -> bool:
    """Whether ``tf2_msgs`` (the real message package) can be imported."""
    try:
        from tf2_msgs.msg import TFMessage  # noqa: F401
    except ImportError:
        return False
    return True


def _set_transform(ts, translation, q_wxyz) -> None:
    tr, rot = ts.transform.translation, ts.transform.rotation
    tr.x, tr.y, tr.z = float(translation[0]), float(translation[1]), float(translation[2])
    rot.w, rot.x, rot.y, rot.z = (float(q_wxyz[0]), float(q_wxyz[1]), float(q_wxyz[2]),
                                  float(q_wxyz[3]))


class RobotDescriptionPublisher:
    """Publishes the vehicle's URDF once on ``robot_description`` (latched for late joiners)."""

    def __init__(self, node, frames: FrameSet, vehicle, topic: str = DESCRIPTION_TOPIC):
        String = msg_class(_T["description"].type)
        self.urdf = urdf_for_vehicle(vehicle, frames)
        self._pub = node.create_publisher(String, topic, qos_profile(_T["description"].qos))
        self._pub.publish(String(data=self.urdf))

    @property
    def publisher(self):
        """The rclpy publisher (its topic name, type and QoS: what the recorder records)."""
        return self._pub


class TfBroadcaster:
    """``/tf`` (world -> body) and ``/tf_static`` (body -> parts) of one vehicle.

    Raises ImportError when ``tf2_msgs`` is missing (check :func:`available` first).  The
    world -> body transform is packed at the odometry rate by the fast path
    (``FastPacker.pack_tf``, :mod:`marine_sim.ros.serialise`) and published here.
    """

    def __init__(self, node, frames: FrameSet, vehicle, *, tf_topic: str = TF_TOPIC,
                 static_topic: str = TF_STATIC_TOPIC):
        from geometry_msgs.msg import TransformStamped
        from tf2_msgs.msg import TFMessage

        self._frames = frames
        self._parts = mounted_parts(vehicle)
        self._pub = node.create_publisher(msg_class(_T["tf"].type), tf_topic,
                                          qos_profile(_T["tf"].qos))
        self._static_pub = node.create_publisher(msg_class(_T["tf_static"].type), static_topic,
                                                 qos_profile(_T["tf_static"].qos))
        self._new_tfmessage, self._new_transform = TFMessage, TransformStamped

    def static_msg(self, t: float = 0.0):
        """body -> every mounted part, stamped ``t`` [s]: translation = the mount position in
        the convention's body axes, rotation = the part axes in the body axes."""
        transforms = []
        for part in self._parts:
            ts = self._new_transform()
            ts.header.stamp = stamp(t)
            ts.header.frame_id = self._frames.body
            ts.child_frame_id = part_frame_id(self._frames, part.name)
            _set_transform(ts, self._frames.body_vec_out(part.position),
                           mount_quat_out(self._frames, part.quaternion))
            transforms.append(ts)
        return self._new_tfmessage(transforms=transforms)

    def publish_static(self, t: float = 0.0) -> None:
        """Publish the static transforms once (transient local: late subscribers get them)."""
        self._static_pub.publish(self.static_msg(t))

    def publish(self, msg) -> None:
        """Publish /tf's TFMessage (or its CDR bytes)."""
        self._pub.publish(msg)

    @property
    def publisher(self):
        """The /tf publisher (topic name, type, QoS)."""
        return self._pub

    @property
    def static_publisher(self):
        """The /tf_static publisher (transient local)."""
        return self._static_pub


class WorldTfPublisher:
    """A world's ``/tf_static``: ``world_frame -> <vehicle>/odom`` for every vehicle's
    FrameSet (its ``origin``: the start position, world axes), all in one latched message
    (tf2 keeps the static transforms of every publisher)."""

    def __init__(self, node, world_frame: str, frame_sets, topic: str = TF_STATIC_TOPIC):
        from geometry_msgs.msg import TransformStamped
        from tf2_msgs.msg import TFMessage

        transforms = []
        for frames in frame_sets:
            ts = TransformStamped()
            ts.header.stamp = stamp(0.0)
            ts.header.frame_id = world_frame
            ts.child_frame_id = frames.world
            _set_transform(ts, *frames.origin_transform_out())
            transforms.append(ts)
        self.msg = TFMessage(transforms=transforms)
        self._pub = node.create_publisher(msg_class(_T["tf_static"].type), topic,
                                          qos_profile(_T["tf_static"].qos))
        self._pub.publish(self.msg)


def make_tf(node, frames, vehicle, recorder):
    """(/tf broadcaster or None, robot_description publisher); without tf2_msgs the node
    runs without TF and says so once."""
    description = RobotDescriptionPublisher(node, frames, vehicle)
    if recorder is not None:    # latched like the topic: a replay hands it to late joiners
        dp = description.publisher
        recorder.add_topic(dp.topic_name, dp.msg_type, dp.qos_profile)
        recorder.write(dp.topic_name, dp.msg_type(data=description.urdf), 0)
    if not available():
        node.get_logger().warning(
            "tf2_msgs is not importable: no /tf or /tf_static (in this repository `bash "
            "tools/build_ros_messages.sh .venv` builds it; a ROS 2 install has it)")
        return None, description
    tf = TfBroadcaster(node, frames, vehicle)
    tf.publish_static(0.0)
    if recorder is not None:
        for p in (tf.publisher, tf.static_publisher):
            recorder.add_topic(p.topic_name, p.msg_type, p.qos_profile)
        recorder.write(tf.static_publisher.topic_name, tf.static_msg(0.0), 0)
    return tf, description
