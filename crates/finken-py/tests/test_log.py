"""The MCAP log of `finken run --out`, read back with the mcap library: every message
decodes and the counts match what was simulated; a killed run leaves a readable log."""

import json
import os
import signal
import struct
import subprocess
import time

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap_protobuf.decoder import DecoderFactory


class JsonDecoderFactory(McapDecoderFactory):
    """Decodes finken's JSON topics."""

    def decoder_for(self, message_encoding, schema):
        return json.loads if message_encoding == "json" else None


def finken_bin() -> str:
    path = os.environ.get("FINKEN_BIN")
    assert path and os.path.exists(path), "set FINKEN_BIN to the built `finken` program"
    return path


def test_log_validates_and_counts_match(tmp_path):
    log = tmp_path / "run.mcap"
    out = subprocess.run(
        [finken_bin(), "run", "real-2", "--seed", "2", "--duration", "5", "--out", str(log), "--json"],
        check=True, capture_output=True, text=True,
    )
    summary = json.loads(out.stdout)
    counts: dict[str, int] = {}
    scenes: dict[str, list] = {}
    telemetry = []
    with open(log, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory(), JsonDecoderFactory()])
        meta = [m for m in reader.iter_metadata() if m.name == "scenario"]
        assert meta and meta[0].metadata["name"] == "real-2" and meta[0].metadata["seed"] == "2"
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if schema.encoding == "jsonschema":
                json.loads(schema.data)
                body = json.loads(message.data)
                assert "copter" in body
                if channel.topic == "/telemetry/finken_sensor_model":
                    telemetry.append(body)
            else:
                # Foxglove's own schemas, decoded by the protobuf descriptors in the log
                assert schema.encoding == "protobuf" and schema.name.startswith("foxglove.")
                scenes.setdefault(channel.topic, []).append(decoded)
    samples = 5 * 50 + 1  # 50 Hz over 5 s, both ends
    assert counts["/truth/pose"] == 2 * samples
    assert counts["/onboard/state"] == 2 * samples
    readings = sum(s["readings"] for c in summary["copters"] for s in c["sonars"])
    assert counts["/sonar/readings"] == readings
    crashes = sum(c["crashed"] for c in summary["copters"])
    assert counts.get("/events", 0) == crashes
    # the 3D scene: the arena once, both copters drawn, their frames at the tracking rate
    assert counts["/scene/arena"] == 1
    arena = scenes["/scene/arena"][0].entities[0]
    assert arena.frame_id == "world" and len(arena.cubes) == 5  # four walls and the floor
    assert {e.id for e in scenes["/scene/copters"][0].entities} == {c["id"] for c in summary["copters"]}
    assert counts["/tf"] == samples
    tf = scenes["/tf"][-1].transforms
    assert [t.child_frame_id for t in tf] == [c["id"] for c in summary["copters"]]
    assert all(t.parent_frame_id == "world" for t in tf)
    assert counts["/scene/sonars"] == 5 * 10 + 1  # 10 Hz
    # telemetry: every delivered FINKEN_SENSOR_MODEL is a message, received after it was sent
    delivered = sum(c["telemetry"]["delivered"] for c in summary["copters"])
    assert len(telemetry) == delivered and delivered > 0
    # 10 Hz per copter over 5 s, less those due before a copter's clock reached the period
    assert all(45 <= c["telemetry"]["queued"] <= 50 for c in summary["copters"])
    assert all(t["received_t"] >= t["sent_t"] + 2 * 78 / 3840 - 1e-9 for t in telemetry)
    assert all(len(t["sonars_cm"]) == 4 and len(t["attitude"]) == 3 for t in telemetry)


def test_a_killed_run_leaves_a_readable_log(tmp_path):
    log = tmp_path / "killed.mcap"
    p = subprocess.Popen([finken_bin(), "run", "real-2", "--duration", "100000", "--out", str(log)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 30
        while time.time() < deadline and (not log.exists() or log.stat().st_size < 2_000_000):
            time.sleep(0.1)
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait()
    assert log.stat().st_size >= 2_000_000, "the run wrote too little before it was killed"
    # the writer streams each chunk with a placeholder length until it is complete, so a
    # stream reader reads every message of the complete chunks, then stops at the cut one
    messages = 0
    with open(log, "rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if type(record).__name__ == "Message":
                    messages += 1
        except (McapError, EOFError, ValueError, struct.error):
            pass  # the record cut off by the kill
    assert messages > 1000, f"only {messages} messages readable"


def test_sigint_and_sigterm_finish_the_log(tmp_path):
    for sig in (signal.SIGINT, signal.SIGTERM):
        log = tmp_path / f"stopped-{sig}.mcap"
        p = subprocess.Popen([finken_bin(), "run", "real-2", "--duration", "100000", "--out", str(log), "--json"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.time() + 30
        while time.time() < deadline and (not log.exists() or log.stat().st_size < 500_000):
            time.sleep(0.1)
        p.send_signal(sig)
        out, err = p.communicate(timeout=30)
        assert p.returncode == 130, err
        assert "interrupted at" in err
        summary = json.loads(out)
        assert summary["completed"] is False and 0 < summary["sim_seconds"] < 100000
        with open(log, "rb") as f:
            reader = make_reader(f)
            stats = reader.get_summary().statistics  # a finished file has its summary
            assert stats.message_count > 1000
            poses = sum(1 for _ in reader.iter_messages(topics=["/truth/pose"]))
        assert poses >= 2 * int(summary["sim_seconds"] * 50)


def test_read_log_gives_the_runs_arrays(tmp_path):
    import numpy as np

    import finken

    log = tmp_path / "run.mcap"
    out = subprocess.run([finken_bin(), "run", "real-2", "--seed", "7", "--duration", "4", "--out", str(log), "--json"],
                         check=True, capture_output=True, text=True)
    summary = json.loads(out.stdout)
    back = finken.read_log(log)
    assert back.complete and back.summary == summary and back.state_hash == summary["state_hash"]
    assert back.copter_ids == ["a", "b"]
    assert back.positions.shape == (201, 2, 3) and back.orientations.shape == (201, 2, 4)
    assert back.height.shape == (201, 2) and back.crashed_at.dtype == bool
    # the same run in Python: the same samples (the log stores f32 as shortest decimals)
    fresh = finken.run("real-2", seed=7, duration=4.0)
    assert np.allclose(back.time, fresh.time)
    assert np.allclose(back.positions, fresh.positions, rtol=0, atol=1e-6)
    assert len(back.readings.time) == len(fresh.readings.time)
    assert list(back.readings.source) == list(fresh.readings.source)
    tel = back.telemetry
    assert len(tel["sent"]) == sum(c["telemetry"]["delivered"] for c in summary["copters"])
    assert (tel["received"] > tel["sent"]).all() and tel["sonars_cm"].shape[1] == 4
    # the figures come from a log as from a run
    from finken import plots

    files = plots.report(back, tmp_path / "fig")
    assert all(f.stat().st_size > 10_000 for f in files)


def test_read_log_of_a_killed_run_and_of_a_bad_file(tmp_path):
    import pytest

    import finken

    log = tmp_path / "killed.mcap"
    p = subprocess.Popen([finken_bin(), "run", "real-2", "--duration", "100000", "--out", str(log)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 30
        while time.time() < deadline and (not log.exists() or log.stat().st_size < 1_000_000):
            time.sleep(0.1)
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait()
    back = finken.read_log(log)
    assert not back.complete and len(back.time) > 100
    assert back.summary["completed"] is False and [c["id"] for c in back.summary["copters"]] == ["a", "b"]
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not a log")
    with pytest.raises(finken.SimulationError, match="bad.mcap"):
        finken.read_log(bad)
    with pytest.raises(finken.SimulationError, match="missing.mcap"):
        finken.read_log(tmp_path / "missing.mcap")
