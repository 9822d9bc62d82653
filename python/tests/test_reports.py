"""cost, robot, info, verify and record against the CLI's `--json` output (compared with `==`:
the same floats, bit for bit), and their errors against the CLI's messages."""

from __future__ import annotations

import _thread
import json
import struct
import threading

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

import graspcue
from conftest import GOLDEN, GOLDEN_GRASPS, SCENARIOS, cli

TASK2 = SCENARIOS / "task2.toml"
# task2.toml's horizontal-bar grasp (it collides later) and a free one (tests/cli_cost.rs).
BAR = [0.0418, -0.0193, 0.0, 1.0, 0.0, 0.0, 0.0]
FREE = [-0.0232, 0.0107, 0.0, 0.70710678, 0.70710678, 0.0, 0.0]


def joined(v):
    return ",".join(repr(float(x)) for x in v)


@pytest.mark.parametrize("grasp", [BAR, FREE])
def test_cost_is_the_clis_json_bit_for_bit(grasp):
    run = cli("cost", "--scenario", TASK2, "--grasp", joined(grasp), "--opening", "0.03", "--json")
    assert run.code == 0, run.err
    expected = json.loads(run.out)
    got = graspcue.cost(TASK2, grasp, opening=0.03)
    assert got == expected
    # == on floats is bitwise here (no NaN in a cost report); the gradients are not all zero.
    assert any(g != 0.0 for g in got["gradient_base"])
    assert (got["collision"] is None) == (grasp is FREE)
    assert graspcue.cost(str(TASK2), tuple(grasp), "h", opening=0.03) == expected


@pytest.mark.parametrize(
    "scenario, kwargs, flags",
    [
        ("task2", {"object": "nope"}, ["--object", "nope"]),
        ("clutter", {"object": "box"}, ["--object", "box"]),
        ("task2", {"opening": 0.5}, ["--opening", "0.5"]),
        ("task2", {"grasp_pose": [0, 0, 0, 0.5, 0, 0, 0.5]}, []),
    ],
)
def test_cost_usage_errors_carry_the_clis_message(scenario, kwargs, flags):
    path = SCENARIOS / f"{scenario}.toml"
    grasp = kwargs.pop("grasp_pose", FREE)
    run = cli("cost", "--scenario", path, "--grasp", joined(grasp), *flags, "--json")
    assert run.code == 2, run.err
    with pytest.raises(graspcue.UsageError) as e:
        graspcue.cost(path, grasp, **kwargs)
    assert str(e.value) == run.error
    assert isinstance(e.value, ValueError) and e.value.exit_code == 2


def test_cost_of_a_bad_scenario_carries_the_clis_message(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(TASK2.read_text().replace("[task]", "[task]\nbogus_field = 1", 1))
    for scenario in [bad, tmp_path / "missing.toml"]:
        run = cli("cost", "--scenario", scenario, "--grasp", joined(FREE), "--json")
        assert run.code == 1, run.err
        with pytest.raises(graspcue.GraspcueError) as e:
            graspcue.cost(scenario, FREE)
        assert str(e.value) == run.error
        assert str(scenario) in str(e.value)


def test_cost_checks_the_pose_before_running():
    with pytest.raises(graspcue.UsageError, match="grasp_pose: expected 7 numbers"):
        graspcue.cost(TASK2, [0.0, 0.0, 0.0])
    with pytest.raises(graspcue.UsageError, match=r"grasp_pose: value 2 \(NaN\) is not a finite number"):
        graspcue.cost(TASK2, [0.0, float("nan"), 0, 1, 0, 0, 0])
    with pytest.raises(TypeError):
        graspcue.cost(TASK2, "0,0,0,1,0,0,0")


READY = [0.0, -0.785398163, 0.0, -2.35619449, 0.0, 1.57079633, 0.785398163]


def test_robot_is_the_clis_json_bit_for_bit():
    qd = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7]
    qdd = [1.0, 0.5, -0.25, 0.125, -2.0, 3.0, -0.1]
    run = cli("robot", "--q", joined(READY), "--qd", joined(qd), "--qdd", joined(qdd), "--json")
    assert run.code == 0, run.err
    got = graspcue.robot(READY, qd, qdd)
    assert got == json.loads(run.out)
    assert len(got["mass_matrix"]) == 7 and got["within_limits"]
    run = cli("robot", "--q", joined(READY), "--json")
    assert graspcue.robot(READY) == json.loads(run.out)


def test_robot_warns_like_the_cli_outside_the_limits():
    q = list(READY)
    q[3] = 0.5  # joint 4's upper limit is about -0.07 rad
    run = cli("robot", "--q", joined(q), "--json")
    assert run.code == 0
    lines = [l[len("warning: ") :] for l in run.err.splitlines() if l.startswith("warning: ")]
    assert len(lines) == 1
    with pytest.warns(graspcue.GraspcueWarning) as w:
        got = graspcue.robot(q)
    assert [str(x.message) for x in w] == lines
    assert got == json.loads(run.out) and not got["within_limits"]


def test_robot_needs_seven_finite_values():
    with pytest.raises(graspcue.UsageError, match="q: expected 7 numbers, got 3"):
        graspcue.robot([0.0, 0.0, 0.0])
    with pytest.raises(graspcue.UsageError, match=r"qd: value 1 \(inf\) is not finite"):
        graspcue.robot(READY, [float("inf")] + [0.0] * 6)


@pytest.mark.parametrize("name", ["task1-p7-seed18.mcap", GOLDEN_GRASPS])
def test_info_is_the_clis_json(name):
    run = cli("info", GOLDEN / name, "--json")
    assert run.code == 0, run.err
    assert graspcue.info(GOLDEN / name) == json.loads(run.out)


def copy_log(src, dst, edit=None):
    """`src` rewritten into `dst` with the `mcap` package (file order, every schema, channel,
    message, metadata record and attachment); `edit(topic, log_time, data)` may change a
    message's bytes."""
    with open(src, "rb") as f, open(dst, "wb") as g:
        r = make_reader(f)
        header = r.get_header()
        summary = r.get_summary()
        w = Writer(g)
        w.start(profile=header.profile, library=header.library)
        schemas = {
            sid: w.register_schema(s.name, s.encoding, s.data)
            for sid, s in sorted(summary.schemas.items())
        }
        channels = {
            cid: w.register_channel(c.topic, c.message_encoding, schemas[c.schema_id], c.metadata)
            for cid, c in sorted(summary.channels.items())
        }
        for _, channel, m in r.iter_messages(log_time_order=False):
            data = edit(channel.topic, m.log_time, m.data) if edit else m.data
            w.add_message(channels[channel.id], m.log_time, data, m.publish_time, m.sequence)
        for a in r.iter_attachments():
            w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        for m in r.iter_metadata():
            w.add_metadata(m.name, m.metadata)
        w.finish()


def test_verify_passes_on_a_golden_and_fails_on_an_edited_copy(tmp_path):
    name = "task1-p7-seed18.mcap"
    run = cli("verify", GOLDEN / name, "--json")
    assert run.code == 0, run.err
    report = graspcue.verify(GOLDEN / name, check=True)
    assert report == json.loads(run.out)[0]
    assert report["passed"] and len(report["checks"]) > 5

    # One tick's alpha, changed by 0.01 in a copy: the tick is found in the table, its
    # value's eight bytes in that tick's /cue message.
    df = graspcue.read_trial(GOLDEN / name)
    row = next(
        r
        for r in df.iter_rows(named=True)
        if r["alpha"] is not None and 0.05 < r["alpha"] < 0.95 and r["t_secs"] > 0.5
    )
    old = struct.pack("<d", row["alpha"])
    new = struct.pack("<d", row["alpha"] + 0.01)

    def edit(topic, t, data):
        if topic == "/cue" and t == row["log_time_nanos"]:
            assert data.count(old) == 1
            return data.replace(old, new)
        return data

    same, edited = tmp_path / "same.mcap", tmp_path / "edited.mcap"
    copy_log(GOLDEN / name, same)
    assert graspcue.verify(same)["passed"], "the rewriting alone keeps the log valid"
    copy_log(GOLDEN / name, edited, edit)
    run = cli("verify", edited, "--json")
    assert run.code == 3
    report = graspcue.verify(edited)
    assert report == json.loads(run.out)[0]
    assert not report["passed"]
    failed = [c for c in report["checks"] if not c["passed"]]
    assert failed and all("/cue" in json.dumps(c["first_mismatch"]) for c in failed)
    assert any("alpha" in json.dumps(c["first_mismatch"]) for c in failed)
    with pytest.raises(graspcue.ChecksFailedError) as e:
        graspcue.verify(edited, check=True)
    assert str(e.value) == cli("verify", edited).error == f"verification failed: {edited}"


def test_record_is_the_clis_trial_byte_for_byte(tmp_path):
    a, b = tmp_path / "py.mcap", tmp_path / "cli.mcap"
    got = graspcue.record(TASK2, "P1", 3, a)
    run = cli("record", "--scenario", TASK2, "--policy", "P1", "--seed", "3", "--out", b, "--json")
    assert run.code == 0, run.err
    expected = json.loads(run.out)
    assert got["log"] == str(a) and expected["log"] == str(b)
    del got["log"], expected["log"]
    assert got == expected
    assert got["policy"] == "P1" and got["seed"] == 3
    assert a.read_bytes() == b.read_bytes()
    assert graspcue.read_trial(a).height > 1000


def test_record_defaults_to_the_scenarios_seed_and_the_clis_file_name(tmp_path, monkeypatch):
    py, cmd = tmp_path / "py", tmp_path / "cli"
    py.mkdir()
    cmd.mkdir()
    monkeypatch.chdir(py)
    got = graspcue.record(SCENARIOS / "task1.toml", "p1")
    run = cli("record", "--scenario", SCENARIOS / "task1.toml", "--policy", "P1", "--json", cwd=cmd)
    assert run.code == 0, run.err
    assert got == json.loads(run.out)
    assert got["log"] == f"task1-P1-{got['seed']}.mcap"
    assert (py / got["log"]).read_bytes() == (cmd / got["log"]).read_bytes()


def test_record_errors_carry_the_clis_message(tmp_path):
    out = tmp_path / "never.mcap"
    for policy in ["P0", "HG-1"]:
        run = cli("record", "--scenario", TASK2, "--policy", policy, "--out", out)
        assert run.code == 2
        with pytest.raises(graspcue.UsageError) as e:
            graspcue.record(TASK2, policy, 1, out)
        assert str(e.value) == run.error
        assert str(e.value).startswith("--policy: unknown policy")
    missing = tmp_path / "missing.toml"
    run = cli("record", "--scenario", missing, "--policy", "P1", "--out", out)
    assert run.code == 1
    with pytest.raises(graspcue.GraspcueError) as e:
        graspcue.record(missing, "P1", 1, out)
    assert str(e.value) == run.error
    assert not out.exists(), "nothing is written on bad input"


def test_ctrl_c_stops_a_recording_and_leaves_a_valid_log(tmp_path):
    out = tmp_path / "stopped.mcap"
    done = threading.Event()
    # HG-1 updated every tick (an option; the default is the seed's 5 Hz), so the recording
    # takes long enough in wall-clock time for the interrupt to land during the reach.
    scenario = tmp_path / "task2-hg1-every-tick.toml"
    scenario.write_text(
        open(TASK2).read() + "\n[policy.hg1]\nupdate_period_secs = 0.0\n"
    )

    def interrupt_once_ticks_are_written():
        # The log starts after the grasp planning with its header (~0.4 MB: the camera
        # cloud); this P2 trial's whole log is ~4 MB. Then SIGINT's Python side, as Ctrl-C.
        while not done.wait(0.02):
            if out.exists() and out.stat().st_size > 1_500_000:
                _thread.interrupt_main()
                return

    watcher = threading.Thread(target=interrupt_once_ticks_are_written)
    watcher.start()
    try:
        with pytest.raises(KeyboardInterrupt) as e:
            graspcue.record(scenario, "P2", 4, out)
    finally:
        done.set()
        watcher.join()
    assert str(e.value).startswith("interrupted at ") and str(out) in str(e.value)
    assert str(e.value).endswith("is finished and valid")
    assert graspcue.info(out)["damage"] == []
    df = graspcue.read_trial(out)
    # Stopped during the reach (the whole trial grasps at 9 s and ends at 9.5 s sim time).
    assert df.height > 100 and df["t_secs"].max() < 8.0
    assert graspcue.verify(out)["passed"]
