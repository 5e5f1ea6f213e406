"""MCAP recorder: ROS 2 messages -> an MCAP file that ``ros2 bag`` and Foxglove open.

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

    Creates nothing: the parent directory must already exist and be writable; an existing
    regular file is overwritten.  A relative path is relative to the node's working directory.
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
    target = p if p.exists() else parent
    if not os.access(target, os.W_OK):
        return f"{where}: {str(target)!r} is not writable"
    return None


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

    def add_topic(self, topic: str, msg_type) -> None:
        """Register a channel for ``topic`` (optional: :meth:`write` registers on first use)."""
        with self._lock:
            self._channel(topic, type_name_of(msg_type))

    def _channel(self, topic: str, tname: str) -> int:
        ch = self._channels.get(topic)
        if ch is None:
            sid = self._schemas.get(tname)
            if sid is None:
                sid = self._writer.register_schema(tname, "ros2msg",
                                                   message_definition(tname).encode())
                self._schemas[tname] = sid
            ch = self._writer.register_channel(topic, "cdr", sid, {"offered_qos_profiles": ""})
            self._channels[topic] = ch
            self._seq[topic] = 0
        return ch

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

    def flush(self) -> None:
        """Hand every message written so far to the OS (closes the chunk in progress)."""
        with self._lock:
            if self._closed or not self._pending:
                return
            if hasattr(self._writer, "flush"):
                self._writer.flush()
            else:
                self._file.flush()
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
