"""The recorder's storage without ROS running: a bag file copied while it is being
written (what a SIGKILL leaves on disk) keeps all but the last flush_period, and
``reindex`` rebuilds what the kill left out, for sqlite3 and mcap."""

from __future__ import annotations

import shutil
import sqlite3
import time
from pathlib import Path

import pytest
import yaml
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from mixadv_ros.graph import contract
from mixadv_ros.nodes.recorder import (
    RECORD_DEPTH,
    DurableBagWriter,
    RecorderConfig,
    bag_qos,
    record_qos,
)
from mixadv_ros.tools.reindex import ReindexError, main, reindex

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
HEADER = "std_msgs/msg/Header"
FLUSH = 0.2


def _header(index: int) -> bytes:
    msg = TYPESTORE.types[HEADER](
        stamp=TYPESTORE.types["builtin_interfaces/msg/Time"](sec=index, nanosec=0),
        frame_id=f"m{index}")
    return bytes(TYPESTORE.serialize_cdr(msg, HEADER))


def _indices(bag: Path) -> list[int]:
    with Reader(bag) as reader:
        return [TYPESTORE.deserialize_cdr(data, c.msgtype).stamp.sec
                for c, _, data in reader.messages()]


def _write_for(writer, connection, seconds: float) -> list[tuple[float, int]]:
    """Small messages for ``seconds``; returns (time written, index) of each."""
    written = []
    start = time.monotonic()
    index = 0
    while time.monotonic() - start < seconds:
        writer.write(connection, time.time_ns(), _header(index))
        written.append((time.monotonic(), index))
        index += 1
        time.sleep(0.002)
    return written


def _snapshot(bag: Path, to: Path) -> Path:
    """The bag's files as they are on disk now: what a SIGKILL at this moment leaves."""
    shutil.copytree(bag, to)
    return to


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_bag_copied_mid_write_keeps_all_but_the_last_flush_period(tmp_path, storage):
    writer = DurableBagWriter(tmp_path / "bag", storage, FLUSH)
    connection = writer.add_connection("/a", HEADER, TYPESTORE, bag_qos(contract.EPISODE_QOS))
    written = _write_for(writer, connection, 1.5)
    killed = _snapshot(tmp_path / "bag", tmp_path / "killed")
    writer.close()
    assert writer.flushes >= 4
    assert not (killed / "metadata.yaml").exists()
    result = reindex(killed)
    kept = _indices(killed)
    assert kept == list(range(len(kept)))  # a prefix, in order, nothing damaged
    last_time = max(t for t, i in written if i == kept[-1])
    # Everything written more than one flush period (and a little slack) before the
    # "kill" is there.
    assert written[-1][0] - last_time <= FLUSH + 0.1, (len(kept), len(written))
    assert result.topics == {"/a": len(kept)}
    # The closed bag has everything, and reindexing it changes no count.
    assert _indices(tmp_path / "bag") == [i for _, i in written]
    before = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())
    again = reindex(tmp_path / "bag")
    after = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())
    info, new = before["rosbag2_bagfile_information"], after["rosbag2_bagfile_information"]
    for key in ("message_count", "topics_with_message_count", "starting_time", "duration",
                "storage_identifier", "relative_file_paths", "version"):
        assert new[key] == info[key], key
    assert again.repairs == []


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_rosbags_own_writer_loses_everything_a_kill_interrupts(tmp_path, storage):
    """The defect DurableBagWriter fixes: with small messages, rosbags' writer keeps the
    sqlite3 transaction open and the mcap chunk in memory, so the same copy keeps
    nothing (this is what the recorder did before)."""
    writer = Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin[storage.upper()])
    writer.open()
    connection = writer.add_connection("/a", HEADER, typestore=TYPESTORE,
                                       offered_qos_profiles=[bag_qos(contract.EPISODE_QOS)])
    _write_for(writer, connection, 0.5)
    killed = _snapshot(tmp_path / "bag", tmp_path / "killed")
    writer.close()
    if storage == "sqlite3":
        reindex(killed)
        assert _indices(killed) == []
    else:
        with pytest.raises(ReindexError, match="magic"):  # not even its header
            reindex(killed)


def test_reindex_rebuilds_an_mcap_cut_at_any_byte(tmp_path):
    writer = DurableBagWriter(tmp_path / "bag", "mcap", 0.05)
    connection = writer.add_connection("/a", HEADER, TYPESTORE, bag_qos(contract.EPISODE_QOS))
    for index in range(60):
        writer.write(connection, 1_000 + index, _header(index))
        if index % 7 == 6:
            writer.flush()
    writer.flush()
    (mcap,) = (tmp_path / "bag").glob("*.mcap")
    data = mcap.read_bytes()
    writer.close()
    previous = -1
    for cut in range(200, len(data), max(1, len(data) // 40)):
        bag = tmp_path / f"cut{cut}"
        bag.mkdir()
        (bag / "cut.mcap").write_bytes(data[:cut])
        try:
            reindex(bag)
        except ReindexError as error:
            assert "never declared" not in str(error)
            continue  # cut before the first chunk was complete
        kept = _indices(bag)
        assert kept == list(range(len(kept)))
        assert len(kept) >= previous  # a longer file never keeps less
        previous = len(kept)
    assert previous >= 55  # whole chunks up to the end of the flushed data


def test_reindex_refuses_what_is_no_bag_with_one_line(tmp_path, capsys):
    with pytest.raises(ReindexError, match="no .db3 or .mcap"):
        reindex(tmp_path)
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "broken.db3").write_bytes(b"not a database at all" * 100)
    with pytest.raises(ReindexError, match="sqlite3"):
        reindex(broken)
    empty = tmp_path / "empty"
    empty.mkdir()
    sqlite3.connect(empty / "empty.db3").close()
    with pytest.raises(ReindexError, match="no rosbag2 tables"):
        reindex(empty)
    assert main([str(broken), str(tmp_path / "missing")]) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 2 and "Traceback" not in err


def test_recorder_settings_and_config_file():
    from ros_harness import ROOT

    values = yaml.safe_load((ROOT / "config" / "recorder.yaml").read_text())
    values = values["/recorder"]["ros__parameters"]
    defaults = RecorderConfig()
    assert values == {name: list(v) if isinstance(v, tuple) else v
                      for name, v in vars(defaults).items()}
    assert RecorderConfig(cells=("cell1",)).cells == ("/cell1",)
    for bad, word in (({"storage": "zip"}, "storage"), ({"cells": ()}, "cells"),
                      ({"cells": ("/a", "/a")}, "duplicates"),
                      ({"output": str(ROOT)}, "never overwritten"),
                      ({"flush_period": 0.0}, "flush_period"),
                      ({"flush_period": float("nan")}, "flush_period")):
        with pytest.raises(ValueError, match=word):
            RecorderConfig(**bad)


def test_recorder_reads_deeper_than_the_contract_but_stores_the_contract_qos():
    deep = record_qos(contract.EPISODE_QOS)
    assert deep.depth == RECORD_DEPTH > contract.EPISODE_QOS.depth
    assert deep.reliability == contract.EPISODE_QOS.reliability
    assert deep.durability == contract.EPISODE_QOS.durability
    assert record_qos(contract.CAMERA_QOS) is contract.CAMERA_QOS  # newest frames only
    assert bag_qos(contract.EPISODE_QOS).depth == contract.EPISODE_QOS.depth
