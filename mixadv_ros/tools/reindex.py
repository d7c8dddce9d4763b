"""``reindex BAG``: make a rosbag2 whose writer was killed readable again.

A bag whose recorder was killed (SIGKILL, a crash) has its storage file but no
``metadata.yaml``, and without it neither ``rosbags`` nor ``ros2 bag`` opens it. This
command rebuilds the metadata from the storage file(s), with no ros2cli needed:

- sqlite3 (``*.db3``): the database is opened read-write once, so sqlite rolls back the
  transaction that was open at the kill (a hot journal); everything committed before it
  stays. ``PRAGMA quick_check`` must then pass. The ``metadata`` table gets the new
  metadata, as a closed bag has it.
- mcap (``*.mcap``): a file without its footer (the writer died before the summary) is
  read record by record up to the last complete chunk and written again, complete with
  message indexes, summary and footer; a complete file is left as it is.

Then ``metadata.yaml`` is written (replacing any old one) from what the storage holds:
each topic's type, serialization format, offered QoS and type hash, the message counts,
start time and duration. A bag that closed cleanly can be reindexed too; the result
lists the same topics and counts.

``python -m mixadv_ros.tools.reindex BAG [BAG ...]`` (console script ``reindex``).
"""

from __future__ import annotations

import argparse
import shutil
import sqlite3
import struct
import sys
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import BinaryIO

import yaml
from rosbags.interfaces import Connection, ConnectionExtRosbag2
from rosbags.rosbag2 import ReaderError, StoragePlugin, Writer
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from rosbags.rosbag2.storage_mcap import McapReader, decompress
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

METADATA_VERSION = 9
SUFFIXES = {".db3": "sqlite3", ".mcap": "mcap"}
MCAP_MAGIC = b"\x89MCAP0\r\n"
_OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_DATA_END = (
    0x02, 0x03, 0x04, 0x05, 0x06, 0x0F)


class ReindexError(RuntimeError):
    """The bag cannot be reindexed (the message says why)."""


@dataclass
class ReindexResult:
    """What ``reindex`` found and did."""

    bag: Path
    storage: str
    files: list[str]
    message_count: int
    topics: dict[str, int]  # topic -> message count
    repairs: list[str] = field(default_factory=list)  # one line per repaired file


def storage_files(bag: Path) -> tuple[str, list[Path]]:
    """The storage identifier and the storage files of ``bag`` (sorted by name)."""
    if not bag.is_dir():
        raise ReindexError(f"{bag} is not a bag directory")
    found = {storage: sorted(p for p in bag.iterdir()
                             if p.is_file() and p.suffix == suffix)
             for suffix, storage in SUFFIXES.items()}
    used = [storage for storage, files in found.items() if files]
    if not used:
        compressed = sorted(p.name for p in bag.iterdir() if p.suffix == ".zstd")
        hint = f" (compressed files {compressed} are not supported)" if compressed else ""
        raise ReindexError(f"{bag} holds no .db3 or .mcap storage file{hint}")
    if len(used) > 1:
        raise ReindexError(f"{bag} holds both .db3 and .mcap files; one storage per bag")
    return used[0], found[used[0]]


# -- sqlite3 -------------------------------------------------------------------------


def recover_sqlite3(path: Path) -> str | None:
    """Roll back the transaction a killed writer left open; check the database.

    Returns a line saying what was repaired, or None if nothing needed it.
    """
    journal = path.with_name(path.name + "-journal")
    hot = journal.exists() and journal.stat().st_size > 0
    try:
        connection = sqlite3.connect(path)
        try:
            # The first read takes a shared lock, which rolls a hot journal back.
            (check,) = connection.execute("PRAGMA quick_check").fetchone()
            tables = {name for (name,) in connection.execute(
                "SELECT name FROM sqlite_master WHERE type = 'table'")}
        finally:
            connection.close()
    except sqlite3.DatabaseError as error:
        raise ReindexError(f"{path}: not a readable sqlite3 database ({error})") from error
    if check != "ok":
        raise ReindexError(f"{path}: sqlite3 quick_check says {check!r}")
    if not {"topics", "messages"} <= tables:
        raise ReindexError(f"{path}: no rosbag2 tables (topics, messages)")
    return f"{path.name}: rolled back the transaction open at the kill" if hot else None


def _store_sqlite3_metadata(path: Path, metadata_text: str) -> None:
    connection = sqlite3.connect(path)
    try:
        tables = {name for (name,) in connection.execute(
            "SELECT name FROM sqlite_master WHERE type = 'table'")}
        if "metadata" in tables:
            with connection:
                connection.execute("DELETE FROM metadata")
                connection.execute(
                    "INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)",
                    (METADATA_VERSION, metadata_text))
    finally:
        connection.close()


# -- mcap ----------------------------------------------------------------------------


def _mcap_complete(path: Path) -> bool:
    reader = McapReader(path)
    try:
        reader.open()
    except ReaderError:
        return False
    reader.close()
    return True


def _records(stream: BinaryIO):
    """(opcode, body) of every complete record; stops at the first truncated one."""
    while True:
        head = stream.read(9)
        if len(head) < 9:
            return
        op, size = head[0], int.from_bytes(head[1:], "little")
        body = stream.read(size)
        if len(body) < size:
            return
        if op in (_OP_FOOTER, _OP_DATA_END):  # the summary repeats what came before
            return
        yield op, body


def _string(bio: BytesIO) -> str:
    (size,) = struct.unpack("<I", bio.read(4))
    return bio.read(size).decode()


def _inner_records(body: bytes):
    """The records of one chunk record."""
    bio = BytesIO(body)
    bio.read(8 + 8)  # message start and end time
    uncompressed_size, crc = struct.unpack("<QI", bio.read(12))
    compression = _string(bio)
    (size,) = struct.unpack("<Q", bio.read(8))
    data = decompress(bio.read(size), compression, uncompressed_size, crc)
    yield from _records(BytesIO(data))


def _rihs01(msgtype: str, encoding: str, msgdef: str) -> str:
    """The type hash of ``msgtype`` from its schema (mcap channels carry none)."""
    store = get_typestore(Stores.EMPTY)
    try:
        store.register(get_types_from_idl(msgdef) if encoding == "ros2idl"
                       else get_types_from_msg(msgdef, msgtype))
        return store.hash_rihs01(msgtype)
    except Exception:  # noqa: BLE001 - whatever the parser refuses: try the known types
        jazzy = get_typestore(Stores.ROS2_JAZZY)
        if msgtype in jazzy.fielddefs:
            return jazzy.hash_rihs01(msgtype)
        raise ReindexError(f"cannot parse the schema of {msgtype}") from None


def rebuild_mcap(path: Path) -> str:
    """Rewrite an mcap file that has no footer: every complete record up to the kill,
    then message indexes, summary and footer. Returns a line saying what was kept."""
    schemas: dict[int, tuple[str, str, str]] = {}  # id -> (name, encoding, data)
    channels: dict[int, Connection] = {}
    tmp = path.parent / f".reindex_{path.stem}"
    if tmp.exists():
        shutil.rmtree(tmp)
    writer = Writer(tmp, version=METADATA_VERSION, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    kept = 0
    try:
        with path.open("rb") as stream:
            if stream.read(8) != MCAP_MAGIC:
                raise ReindexError(f"{path}: not an mcap file (bad magic)")
            queue = [_records(stream)]
            while queue:
                for op, body in queue[-1]:
                    if op == _OP_CHUNK:
                        try:
                            queue.append(_inner_records(body))
                        except (ReaderError, ValueError, struct.error) as error:
                            raise ReindexError(f"{path}: a damaged chunk ({error})") from error
                        break
                    kept += _replay_record(op, body, schemas, channels, writer)
                else:
                    queue.pop()
    except BaseException:
        writer.abort()
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    writer.close()
    (tmp / f"{tmp.name}.mcap").replace(path)
    shutil.rmtree(tmp)
    return f"{path.name}: rebuilt its summary; kept {kept} messages on {len(channels)} topics"


def _replay_record(op: int, body: bytes, schemas: dict, channels: dict,
                   writer: Writer) -> int:
    """Write one mcap record into ``writer``; returns 1 for a message, else 0."""
    bio = BytesIO(body)
    # Writers may repeat schemas and channels in every chunk: the first one counts.
    if op == _OP_SCHEMA:
        (sid,) = struct.unpack("<H", bio.read(2))
        if sid in schemas:
            return 0
        name, encoding = _string(bio), _string(bio)
        schemas[sid] = (name, encoding, _string(bio))
    elif op == _OP_CHANNEL:
        cid, sid = struct.unpack("<HH", bio.read(4))
        if cid in channels:
            return 0
        topic, encoding = _string(bio), _string(bio)
        meta = BytesIO(bio.read(struct.unpack("<I", bio.read(4))[0]))
        values = {}
        while meta.tell() < len(meta.getbuffer()):
            key = _string(meta)
            values[key] = _string(meta)
        name, schema_encoding, msgdef = schemas[sid]
        channels[cid] = writer.add_connection(
            topic, name, msgdef=msgdef, rihs01=_rihs01(name, schema_encoding, msgdef),
            serialization_format=encoding,
            offered_qos_profiles=parse_qos(values.get("offered_qos_profiles", "")))
    elif op == _OP_MESSAGE:
        cid, _sequence, log_time, _publish_time = struct.unpack("<HIQQ", bio.read(22))
        if cid not in channels:
            raise ReindexError(f"a message on channel {cid} that was never declared")
        writer.write(channels[cid], log_time, body[22:])
        return 1
    return 0


# -- metadata ------------------------------------------------------------------------


def _read_storage(path: Path, storage: str):
    reader = Sqlite3Reader(path) if storage == "sqlite3" else McapReader(path)
    try:
        reader.open()
    except ReaderError as error:
        raise ReindexError(f"{path}: {error}") from error
    try:
        return list(reader.connections), reader.metadata
    finally:
        reader.close()


def _digest(connection: Connection) -> str:
    if connection.digest:
        return connection.digest
    return _rihs01(connection.msgtype, "ros2msg" if connection.msgdef.format.name == "MSG"
                   else "ros2idl", connection.msgdef.data)


def bag_metadata(bag: Path, storage: str, files: list[Path]) -> dict:
    """The ``rosbag2_bagfile_information`` of ``files`` (as ``rosbags``' writer
    writes it on close)."""
    topics: dict[tuple, dict] = {}
    entries = []
    start, end, total = 2**63 - 1, 0, 0
    for path in files:
        connections, meta = _read_storage(path, storage)
        for c in connections:
            if not isinstance(c.ext, ConnectionExtRosbag2):
                continue
            qos = dump_qos_v9(c.ext.offered_qos_profiles)
            key = (c.topic, c.msgtype, c.ext.serialization_format, str(qos))
            entry = topics.setdefault(key, {
                "topic_metadata": {"name": c.topic, "type": c.msgtype,
                                   "serialization_format": c.ext.serialization_format,
                                   "offered_qos_profiles": qos,
                                   "type_description_hash": _digest(c)},
                "message_count": 0})
            entry["message_count"] += c.msgcount
        count = meta.message_count
        file_start = meta.start_time if count else 0
        file_duration = max(0, meta.end_time - 1 - meta.start_time) if count else 0
        entries.append({"path": path.name,
                        "starting_time": {"nanoseconds_since_epoch": file_start},
                        "duration": {"nanoseconds": file_duration},
                        "message_count": count})
        if count:
            start, end = min(start, meta.start_time), max(end, meta.end_time - 1)
        total += count
    return {
        "version": METADATA_VERSION,
        "storage_identifier": storage,
        "relative_file_paths": [p.name for p in files],
        "duration": {"nanoseconds": max(0, end - start) if total else 0},
        "starting_time": {"nanoseconds_since_epoch": start if total else 0},
        "message_count": total,
        "topics_with_message_count": list(topics.values()),
        "compression_format": "",
        "compression_mode": "",
        "files": entries,
        "custom_data": None,
        "ros_distro": "rosbags",
    }


def _dump(data: dict) -> str:
    return yaml.safe_dump(data, default_flow_style=False, sort_keys=False)


def reindex(bag: Path | str) -> ReindexResult:
    """Repair the storage files of ``bag`` if a kill left them unfinished, and write
    its ``metadata.yaml``.

    Raises
    ------
    ReindexError
        The directory holds no storage file, or one that cannot be read.
    """
    bag = Path(bag)
    storage, files = storage_files(bag)
    repairs = []
    for path in files:
        if storage == "sqlite3":
            line = recover_sqlite3(path)
        else:
            line = None if _mcap_complete(path) else rebuild_mcap(path)
        if line:
            repairs.append(line)
    info = bag_metadata(bag, storage, files)
    if storage == "sqlite3":
        for path in files:
            _store_sqlite3_metadata(path, _dump(info).strip())
    tmp = bag / "metadata.yaml.tmp"
    tmp.write_text(_dump({"rosbag2_bagfile_information": info}), "utf8")
    tmp.replace(bag / "metadata.yaml")
    return ReindexResult(
        bag, storage, [p.name for p in files], info["message_count"],
        {t["topic_metadata"]["name"]: t["message_count"]
         for t in info["topics_with_message_count"]}, repairs)


def main(args: list[str] | None = None) -> int:
    """Console script ``reindex``: one line per repair and per bag; exit 1 on a bag
    that cannot be reindexed."""
    parser = argparse.ArgumentParser(
        prog="reindex", description="Rebuild metadata.yaml (and an unfinished mcap "
                                    "summary) of rosbag2 bags whose writer was killed.")
    parser.add_argument("bags", nargs="+", type=Path, help="bag directories")
    options = parser.parse_args(args)
    status = 0
    for bag in options.bags:
        try:
            result = reindex(bag)
        except (ReindexError, OSError) as error:
            print(f"reindex: {error}", file=sys.stderr)
            status = 1
            continue
        for line in result.repairs:
            print(f"{bag}: {line}")
        print(f"{bag}: {result.storage}, {result.message_count} messages on "
              f"{sum(1 for n in result.topics.values() if n)} of {len(result.topics)} "
              f"topics; wrote {bag / 'metadata.yaml'}")
    return status


if __name__ == "__main__":
    raise SystemExit(main())
