"""MCAP logs written by poise's real logger (DESIGN §8), read by the ``mcap`` package.

Foxglove and the ``mcap`` package must read what poise writes: a finished file through
the indexed reader, and a file whose writer was SIGKILLed through the streaming reader
up to its last complete chunk. ``poise.read_log`` must agree with both.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import poise

mcap_reader = pytest.importorskip("mcap.reader")
mcap_exceptions = pytest.importorskip("mcap.exceptions")

TOPICS = ["/command", "/disturbance", "/reference", "/solver", "/state"]


def test_finished_file_reads_in_mcap_and_poise(tmp_path):
    path = tmp_path / "run.mcap"
    samples, n = 300, 250
    summary = poise.write_synthetic_log(str(path), samples, n)
    assert summary["written"] == samples
    assert summary["messages"] == 5 * samples

    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f)
        info = reader.get_summary()
        assert info is not None, "a finished file has a summary section"
        topics = sorted(c.topic for c in info.channels.values())
        assert topics == TOPICS
        for channel in info.channels.values():
            assert channel.message_encoding == "json"
            schema = info.schemas[channel.schema_id]
            assert schema.encoding == "jsonschema"
            assert json.loads(schema.data)["type"] == "object"
        assert info.statistics.message_count == 5 * samples
        commands = [
            (message.log_time, json.loads(message.data))
            for _, channel, message in reader.iter_messages(topics=["/command"])
        ]
    assert len(commands) == samples
    for k, (log_time, msg) in enumerate(commands):
        t = k * 0.01
        assert msg["t"] == t
        assert log_time == round(t * 1e9)
        assert msg["x"]["predicted_cop"] == [t + i / 1000.0 for i in range(n)]
        assert msg["y"]["predicted_cop"] == [t - i / 1000.0 for i in range(n)]

    log = poise.read_log(str(path), strict=True)
    assert poise.log_truncated(str(path)) is None
    assert sorted(log) == TOPICS
    k = np.arange(samples)
    np.testing.assert_array_equal(log["/state"]["t"], k * 0.01)
    np.testing.assert_array_equal(log["/state"]["x.x"], k / 1000.0)
    np.testing.assert_array_equal(log["/state"]["y.x"], -k / 1000.0)
    np.testing.assert_array_equal(log["/solver"]["x.iterations"], k.astype(float))
    assert list(log["/solver"]["x.status"]) == ["Solved"] * samples
    predicted = log["/command"]["x.predicted_cop"]
    assert predicted.shape == (samples, n)
    np.testing.assert_array_equal(predicted, k[:, None] * 0.01 + np.arange(n)[None, :] / 1000.0)
    assert log["/state"]["log_time_ns"].dtype == np.uint64


WRITER = textwrap.dedent(
    """
    import sys, poise
    poise.write_synthetic_log(sys.argv[1], 10**9, 250, pace_s=0.001,
                              chunk_size=64 * 1024, flush_interval_s=0.05)
    """
)


@pytest.mark.skipif(os.name != "posix", reason="SIGKILL")
def test_killed_writer_leaves_readable_chunks(tmp_path):
    path = tmp_path / "killed.mcap"
    child = subprocess.Popen([sys.executable, "-c", WRITER, str(path)])
    try:
        deadline = time.monotonic() + 60
        while not path.exists() or path.stat().st_size < 128 * 1024:
            assert child.poll() is None, "the writer died by itself"
            assert time.monotonic() < deadline, "the writer wrote too little"
            time.sleep(0.02)
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    assert child.returncode == -signal.SIGKILL

    # No footer, so the indexed reader has nothing; the streaming reader reads every
    # complete chunk, then meets the end of the file. log_time_order=False: sorting
    # would collect every message first and lose them all to that final error.
    seen = {topic: [] for topic in TOPICS}
    with open(path, "rb") as f:
        reader = mcap_reader.NonSeekingReader(f)
        with pytest.raises(mcap_exceptions.McapError):
            for _, channel, message in reader.iter_messages(log_time_order=False):
                seen[channel.topic].append(json.loads(message.data))
    counts = {topic: len(msgs) for topic, msgs in seen.items()}
    rows = counts["/state"]
    assert rows >= 50, counts
    assert set(counts.values()) == {rows}, "chunks end between ticks"
    assert [m["t"] for m in seen["/state"]] == [k * 0.01 for k in range(rows)]

    assert poise.log_truncated(str(path)) is not None
    with pytest.raises(poise.PoiseError):
        poise.read_log(str(path), strict=True)
    log = poise.read_log(str(path))
    assert len(log["/state"]["t"]) == rows, "poise reads what mcap reads"
    np.testing.assert_array_equal(log["/state"]["x.x"], np.arange(rows) / 1000.0)


def test_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        poise.read_log(str(tmp_path / "missing.mcap"))
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file")
    with pytest.raises(poise.PoiseError):
        poise.read_log(str(bad))
    with pytest.raises(ValueError):
        poise.write_synthetic_log(str(tmp_path / "x.mcap"), 1, 10, axes=3)
    with pytest.raises(ValueError):
        poise.write_synthetic_log(str(tmp_path / "x.mcap"), 1, 10, compression="lzma")


def test_a_fifo_or_a_directory_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.mcap"
    os.mkfifo(fifo)
    # Reading a FIFO nobody writes would block for ever; it is refused at once.
    with pytest.raises(poise.PoiseError, match="not a regular file"):
        poise.read_log(str(fifo))
    with pytest.raises(poise.PoiseError, match="not a regular file"):
        poise.read_log(str(tmp_path))


def test_undecodable_messages_are_skipped_and_reported(tmp_path):
    """A channel of another encoding and a malformed JSON message no longer hide the
    rest of the log (a protobuf MCAP read as {}, one bad message made the log
    unreadable): the JSON messages are read, the others reported."""
    mcap_writer = pytest.importorskip("mcap.writer")
    path = tmp_path / "mixed.mcap"
    with open(path, "wb") as f:
        w = mcap_writer.Writer(f)
        w.start()
        js = w.register_schema("s", "jsonschema", b"{}")
        pb = w.register_schema("p", "protobuf", b"")
        good = w.register_channel("/state", "json", js)
        other = w.register_channel("/pose", "protobuf", pb)
        for k in range(3):
            w.add_message(good, log_time=k, publish_time=k, data=json.dumps({"t": k * 0.1}).encode())
            w.add_message(other, log_time=k, publish_time=k, data=b"\x08\x01")
        w.add_message(good, log_time=9, publish_time=9, data=b"{not json")
        w.finish()
    with pytest.warns(UserWarning, match="/pose: 3 message") as caught:
        log = poise.read_log(str(path))
    text = str(caught[0].message)
    assert "protobuf" in text and "/state: 1 message" in text and "not JSON" in text, text
    np.testing.assert_allclose(log["/state"]["t"], [0.0, 0.1, 0.2])
    assert "/pose" not in log
    with pytest.raises(poise.PoiseError, match="not decoded"):
        poise.read_log(str(path), strict=True)


def test_one_axis(tmp_path):
    path = tmp_path / "one.mcap"
    poise.write_synthetic_log(str(path), 5, 3, axes=1, compression="none")
    log = poise.read_log(str(path), strict=True)
    assert all(not key.startswith("y.") for key in log["/state"])
    assert log["/command"]["x.predicted_cop"].shape == (5, 3)


def leaves(value, path=(), index=()):
    """Every leaf of a JSON message: (dotted field name, array indices, value)."""
    if isinstance(value, dict):
        for key, item in value.items():
            yield from leaves(item, (*path, key), index)
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from leaves(item, path, (*index, i))
    else:
        yield ".".join(path), index, value


def test_a_walk_log_reads_back_every_field_of_every_channel(tmp_path):
    """Each leaf of each message, as the official ``mcap`` reader gives it, is at its
    place in ``read_log``'s columns: joint names, frame ids and contact labels as
    strings, transforms and scene entities as arrays (one axis per JSON array)."""
    path = tmp_path / "walk.mcap"
    result = poise.walk("g1-stand", log=str(path), log_every=100)
    log = poise.read_log(str(path), strict=True)
    with open(path, "rb") as f:
        messages = [
            (channel.topic, json.loads(message.data))
            for _, channel, message in mcap_reader.make_reader(f).iter_messages(log_time_order=True)
        ]
    assert {topic for topic, _ in messages} == set(log)
    assert {"/tf", "/joint_states", "/contacts", "/contact_forces", "/robot_description"} <= set(log)
    rows: dict[str, int] = {}
    checked = {"text": 0, "number": 0}
    for topic, message in messages:
        row = rows.get(topic, 0)
        rows[topic] = row + 1
        for name, index, value in leaves(message):
            column = log[topic][name]
            got = column[row]
            for i in index:
                got = got[i]
            if isinstance(value, str):
                assert isinstance(got, str) and got == value, (topic, name, row, index)
                checked["text"] += 1
            elif value is None:
                assert np.isnan(got), (topic, name, row, index)
            else:
                assert float(got) == float(value), (topic, name, row, index, got, value)
                checked["number"] += 1
    assert rows["/joint_states"] == result.log["records"]
    assert checked["text"] > 1000 and checked["number"] > 10000
    names = log["/joint_states"]["name"]
    assert names.shape == (rows["/joint_states"], 29) and names[0, 0] == "left_hip_pitch_joint"
    assert log["/tf"]["transforms.child_frame_id"][0, 0] != ""
    assert log["/contact_forces"]["points.position"].shape[1:] == (8, 3)
    # No field holding text reads as numbers.
    text_fields = {(t, n) for t, m in messages for n, _, v in leaves(m) if isinstance(v, str)}
    for topic, name in text_fields:
        assert log[topic][name].dtype.kind == "U", (topic, name)
