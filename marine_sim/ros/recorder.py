"""Recorder: ROS 2 messages -> a rosbag2 bag (MCAP storage) that ``ros2 bag``, Foxglove and
the ``rosbags`` library open.

The ``record`` path names the MCAP file; its directory is the bag folder: beside the file
the recorder keeps ``metadata.yaml`` as rosbag2 (format version 9, ROS 2 Jazzy) writes it:
storage ``mcap``, every topic with its type, ``cdr`` serialisation, the QoS profile it was
offered with (``/tf_static`` and ``robot_description`` transient local, so a replay latches
them), its message count, the bag's duration, starting time and file list. The metadata is
rewritten at every flush, so a killed node leaves a bag whose metadata counts what was
flushed. One bag per directory: a new recording in it replaces ``metadata.yaml`` (an earlier
.mcap file stays, no longer listed). Time: log and publish times are the messages' sim time,
which starts at 0, so tools that show dates show 1970-01-01 (``custom_data`` says so).

Profile ``ros2``, schemas encoded ``ros2msg`` (the concatenated .msg definitions, dependencies
after ``====`` separators with ``MSG: pkg/Type`` headers, as rosbag2 writes them), messages
encoded ``cdr`` by rclpy's own serializer, with the alignment padding (uninitialised memory
there) zeroed by :mod:`marine_sim.ros.cdr`, so identical runs record identical bytes.
Message definitions are read from ``share/<pkg>/msg/<Type>.msg`` on ``AMENT_PREFIX_PATH`` (and
``sys.prefix``, where the PyPI ROS wheels put them).

Thread-safe: callbacks (executor thread) and the physics loop (main thread) both write.
Log/publish times are the message's sim time [ns].
"""
from __future__ import annotations

import os
import re
import struct
import sys
import threading
from pathlib import Path

from marine_sim.ros.cdr import zero_padding

SEPARATOR = "=" * 80
MCAP0_MAGIC = b"\x89MCAP0\r\n"    # first and last 8 bytes of an MCAP file (the format spec)


def _search_roots() -> list[Path]:
    roots = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    roots.append(Path(sys.prefix))
    return roots


def _msg_file(pkg: str, name: str) -> Path:
    for root in _search_roots():
        f = root / "share" / pkg / "msg" / f"{name}.msg"
        if f.is_file():
            return f
    raise FileNotFoundError(f"message definition {pkg}/msg/{name}.msg not found under "
                            f"AMENT_PREFIX_PATH or {sys.prefix}/share")


_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
               "int32", "uint32", "int64", "uint64", "string", "wstring", "time", "duration"}


def _dependencies(pkg: str, text: str) -> list[tuple[str, str]]:
    deps = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        ftype = line.split()[0]
        if "=" in line.split()[1] if len(line.split()) > 1 else False:
            continue  # constant
        base = re.sub(r"\[.*\]$", "", ftype)
        base = re.sub(r"<=\d+$", "", base)
        if base in _PRIMITIVES:
            continue
        if "/" in base:
            parts = base.split("/")
            deps.append((parts[0], parts[-1]))
        else:
            deps.append((pkg, base))
    return deps


def message_definition(type_name: str) -> str:
    """Full ros2msg definition text of ``pkg/msg/Type`` with every dependency appended."""
    pkg, _, name = type_name.split("/")
    main = _msg_file(pkg, name).read_text()
    parts, seen, queue = [main.rstrip("\n")], set(), _dependencies(pkg, main)
    while queue:
        dpkg, dname = queue.pop(0)
        if (dpkg, dname) in seen:
            continue
        seen.add((dpkg, dname))
        text = _msg_file(dpkg, dname).read_text()
        parts.append(f"{SEPARATOR}\nMSG: {dpkg}/{dname}\n{text.rstrip(chr(10))}")
        queue += _dependencies(dpkg, text)
    return "\n".join(parts) + "\n"


def type_name_of(msg_or_cls) -> str:
    """'nav_msgs/msg/Odometry' for an rclpy message (class or instance)."""
    cls = msg_or_cls if isinstance(msg_or_cls, type) else type(msg_or_cls)
    pkg = cls.__module__.split(".")[0]
    return f"{pkg}/msg/{cls.__name__}"


class RecordPathError(ValueError):
    """The ``record`` path cannot be written (the message names the parameter and the fix)."""


def check_record_path(path: str) -> str | None:
    """Why ``path`` cannot be the ``record`` file, or None if it can (empty = recording off).

    Creates nothing: the parent directory must already exist and be writable (it becomes the
    bag folder, with metadata.yaml); an existing regular file is overwritten.  A relative path is relative to the node's working directory.
    """
    if not path:
        return None
    where = f"`record` = {path!r}"
    p = Path(path)
    if p.is_dir():
        return f"{where} is a directory; name a file in it, e.g. {str(p / 'run.mcap')!r}"
    if path.endswith(("/", os.sep)):
        return f"{where} ends with a path separator (a directory name); name an .mcap file"
    parent = p.parent
    if not parent.is_dir():
        existing = parent
        while not existing.exists() and existing != existing.parent:
            existing = existing.parent
        if existing.exists() and not existing.is_dir():
            return f"{where}: {str(existing)!r} is a file, not a directory"
        return (f"{where}: directory {str(parent)!r} does not exist (the recorder creates no "
                "directories: create it first)")
    if p.exists() and not p.is_file():
        return f"{where} exists and is not a regular file"
    # the directory takes metadata.yaml beside the file (the bag), so it must be writable too
    for target in ([p] if p.exists() else []) + [parent]:
        if not os.access(target, os.W_OK):
            return f"{where}: {str(target)!r} is not writable"
    return None


METADATA = "metadata.yaml"   # rosbag2's name for the bag's description, in the bag folder
BAG_VERSION = 9              # rosbag2 metadata format of ROS 2 Jazzy (QoS as a YAML list)
# rmw's infinite duration as rosbag2 writes it (deadline, lifespan, liveliness lease)
_INFINITE = {"sec": 9223372036, "nsec": 854775807}
SIM_TIME_NOTE = ("log and publish times are sim time from 0 (tools that show dates show "
                 "1970-01-01)")


def qos_dict(profile=None) -> dict:
    """An rclpy QoSProfile (or an int depth, as rclpy takes one; None: reliable, volatile,
    keep last 10) as rosbag2 records an offered QoS profile."""
    if profile is None or isinstance(profile, int):
        return {"history": "keep_last", "depth": int(profile or 10),
                "reliability": "reliable", "durability": "volatile",
                "deadline": dict(_INFINITE), "lifespan": dict(_INFINITE),
                "liveliness": "automatic", "liveliness_lease_duration": dict(_INFINITE),
                "avoid_ros_namespace_conventions": False}
    out = qos_dict(int(profile.depth) or 1)
    out.update(history=profile.history.name.lower(),
               reliability=profile.reliability.name.lower(),
               durability=profile.durability.name.lower(),
               liveliness=profile.liveliness.name.lower(),
               avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))
    return out


def _yaml(data) -> str:
    import yaml

    return yaml.safe_dump(data, default_flow_style=False, sort_keys=False)


FLUSH_PERIOD_S = 0.5       # wall clock between hand-overs of the chunk in progress to the OS
LOSS_BOUND_S = 1.0         # stated: a crash loses at most this much (wall clock) of messages
CHUNK_SIZE = 256 * 1024    # bytes (uncompressed) at which a chunk is closed anyway


class McapRecorder:
    """Write ROS 2 messages to ``path`` (its directory must exist, see :func:`check_record_path`).

    Crash-safe to :data:`LOSS_BOUND_S`: every :data:`FLUSH_PERIOD_S` of wall clock a background
    thread closes the chunk in progress and hands it to the OS, so a killed process (SIGKILL,
    segfault, OOM) leaves a file that holds every message up to at most 1 s before the end.
    Such a file lacks its summary and footer: :func:`read_messages` (or ``mcap recover``)
    reads it linearly up to the cut.  Not fsync'ed: an OS crash or power loss may lose more.
    """

    def __init__(self, path: str | os.PathLike, metadata: dict | None = None):
        from mcap.writer import CompressionType, Writer

        from rclpy.serialization import serialize_message

        problem = check_record_path(os.fspath(path))
        if problem:
            raise RecordPathError(problem)
        self.path = Path(path)
        try:
            self._file = open(self.path, "wb")
        except OSError as e:
            raise RecordPathError(f"`record` = {str(path)!r}: {e.strerror}") from None
        # an mcap without Writer.flush (closes the open chunk; 1.6 has it) cannot bound a
        # chunk's age: write un-chunked (uncompressed) records, flushed by the same thread
        chunked = hasattr(Writer, "flush")
        self._writer = Writer(self._file, chunk_size=CHUNK_SIZE, use_chunking=chunked,
                              compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="marine_sim recorder")
        self._serialize = serialize_message
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        self._types: dict[str, str] = {}      # topic -> type name
        self._qos: dict[str, dict] = {}       # topic -> offered QoS (rosbag2's keys)
        self._first = self._last = None       # log times [ns] of the first and last message
        self._lock = threading.Lock()
        self._closed = False
        self._pending = True           # written since the last flush (the header, at first)
        self._flush_error: OSError | None = None
        self.count = 0
        if metadata:
            self._writer.add_metadata("marine_sim", {str(k): str(v) for k, v in metadata.items()})
        self.flush()
        self._stop = threading.Event()
        self._flusher = threading.Thread(target=self._flush_periodically, daemon=True,
                                         name="mcap-recorder-flush")
        self._flusher.start()

    def add_topic(self, topic: str, msg_type, qos=None) -> None:
        """Register ``topic`` with the QoS it is offered (or taken) with: an rclpy QoSProfile
        or depth (None: reliable, volatile, keep last 10); :meth:`write` registers an unknown
        topic on first use with that default."""
        with self._lock:
            self._channel(topic, type_name_of(msg_type), qos)

    def _channel(self, topic: str, tname: str, qos=None) -> int:
        ch = self._channels.get(topic)
        if ch is None:
            sid = self._schemas.get(tname)
            if sid is None:
                sid = self._writer.register_schema(tname, "ros2msg",
                                                   message_definition(tname).encode())
                self._schemas[tname] = sid
            self._qos[topic] = qos_dict(qos)
            self._types[topic] = tname
            # rosbag2's MCAP channel metadata: the offered profiles as one YAML string
            ch = self._writer.register_channel(
                topic, "cdr", sid, {"offered_qos_profiles": _yaml([self._qos[topic]]).strip()})
            self._channels[topic] = ch
            self._seq[topic] = 0
            self._pending = True
        return ch

    def bag_metadata(self) -> dict:
        """The bag's ``metadata.yaml`` content (rosbag2 format :data:`BAG_VERSION`) as of the
        messages written so far."""
        first = self._first or 0
        duration = (self._last - first) if self._last is not None else 0
        name = self.path.name
        return {"rosbag2_bagfile_information": {
            "version": BAG_VERSION, "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": first},
            "message_count": self.count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": topic, "type": self._types[topic],
                                    "serialization_format": "cdr",
                                    "offered_qos_profiles": [self._qos[topic]],
                                    "type_description_hash": ""},
                 "message_count": self._seq[topic]} for topic in self._channels],
            "compression_format": "", "compression_mode": "",
            "relative_file_paths": [name],
            "files": [{"path": name, "starting_time": {"nanoseconds_since_epoch": first},
                       "duration": {"nanoseconds": duration}, "message_count": self.count}],
            "custom_data": {"marine_sim.time": SIM_TIME_NOTE},
            "ros_distro": "jazzy"}}

    def _write_metadata(self) -> None:
        """metadata.yaml beside the file, replaced atomically (a reader never sees half)."""
        meta = self.path.parent / METADATA
        tmp = meta.with_name(METADATA + ".tmp")
        tmp.write_text(_yaml(self.bag_metadata()))
        os.replace(tmp, meta)

    def write(self, topic: str, msg, t_ns: int) -> None:
        """Record ``msg`` on ``topic`` at sim time ``t_ns`` [ns] (log and publish time)."""
        self.write_cdr(topic, type_name_of(msg), zero_padding(self._serialize(msg), msg), t_ns)

    def write_cdr(self, topic: str, type_name: str, data: bytes, t_ns: int) -> None:
        """Record serialized CDR ``data`` (padding zeroed) of a ``type_name`` message
        ('nav_msgs/msg/Odometry') on ``topic`` at sim time ``t_ns`` [ns]."""
        with self._lock:
            if self._flush_error is not None:   # the disk failed in the flusher: fail here
                raise self._flush_error
            if self._closed:
                return
            self._pending = True
            ch = self._channel(topic, type_name)
            self._seq[topic] += 1
            self._writer.add_message(ch, log_time=int(t_ns), publish_time=int(t_ns),
                                     data=data, sequence=self._seq[topic])
            self.count += 1
            t_ns = int(t_ns)
            if self._first is None or t_ns < self._first:
                self._first = t_ns
            if self._last is None or t_ns > self._last:
                self._last = t_ns

    def flush(self) -> None:
        """Hand every message written so far to the OS (closes the chunk in progress)."""
        with self._lock:
            if self._closed or not self._pending:
                return
            if hasattr(self._writer, "flush"):
                self._writer.flush()
            else:
                self._file.flush()
            self._write_metadata()     # after the data it counts is on its way to the disk
            self._pending = False

    def _flush_periodically(self) -> None:
        while not self._stop.wait(FLUSH_PERIOD_S):
            try:
                self.flush()
            except OSError as e:   # e.g. disk full: surfaces in the next write()
                self._flush_error = e
                return

    def close(self) -> None:
        """Finish the file (summary, footer) and stop the flusher; idempotent."""
        self._stop.set()
        if self._flusher is not threading.current_thread():
            self._flusher.join(2 * FLUSH_PERIOD_S + 1.0)
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._writer.finish()
            self._file.close()
            self._write_metadata()


def recording_complete(path) -> bool:
    """True if the MCAP file at ``path`` was finished (ends with its footer magic)."""
    with open(path, "rb") as f:
        f.seek(0, os.SEEK_END)
        if f.tell() < 2 * len(MCAP0_MAGIC):
            return False
        f.seek(-len(MCAP0_MAGIC), os.SEEK_END)
        return f.read() == MCAP0_MAGIC


def read_messages(path):
    """(topic, schema name, decoded message, log_time ns) from an MCAP file (tests, mission).

    A finished file is read through its index; an unfinished one (the recorder was killed) is
    read linearly up to the last complete record.
    """
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader, make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        complete = recording_complete(path)
        if complete:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
        else:
            reader = NonSeekingReader(f, decoder_factories=[DecoderFactory()])
        # file order: in log-time order the reader sorts first, and fails at the cut unread
        items = reader.iter_decoded_messages(log_time_order=complete)
        while True:
            try:
                schema, channel, message, decoded = next(items)
            except StopIteration:
                return
            except (McapError, struct.error):   # the cut: a record the crash left incomplete
                return
            yield channel.topic, schema.name, decoded, message.log_time
