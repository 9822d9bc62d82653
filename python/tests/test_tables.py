"""read_trial, read_study and read_pool on the golden logs, against `graspcue dump`'s text
(every tick's joint states, cue, HG-1 cost and phase), `graspcue robot` (the TCP pose),
`graspcue analyze`'s trials.csv (the per-trial table) and the dumped ranking (the pool)."""

from __future__ import annotations

import csv
import json
import math
import shutil

import polars as pl
import pytest

import graspcue
from conftest import (
    GOLDEN,
    GOLDEN_GRASPS,
    GOLDEN_TRIALS,
    cli,
    dumped_float,
    parse_dump,
    unquote,
)

TOPICS = [
    "/slave/joint_states",
    "/master/joint_states",
    "/cue",
    "/cost",
    "/operator/intent",
    "/trial/events",
    "/grasps/ranking",
]


def joint_names(fields: dict) -> list:
    return [unquote(fields[f"name[{i}]"]) for i in range(int(fields["name.len"]))]


def check_joints(df: pl.DataFrame, prefix: str, messages: list) -> None:
    """Every row's `<prefix>_<joint>_*` equals the dumped message at its log time (null where
    there is none)."""
    by_time = {t: f for t, f in messages}
    assert len(by_time) == len(messages), "one message per log time"
    names = joint_names(messages[0][1])
    times = df["log_time_nanos"].to_list()
    assert set(by_time) <= set(times), f"{prefix}: a message between ticks"
    for i, name in enumerate(names):
        short = name[len("master_") :] if name.startswith("master_") else name
        for field in ["position", "velocity", "effort"]:
            col = df[f"{prefix}_{short}_{field}"].to_list()
            for t, v in zip(times, col):
                m = by_time.get(t)
                if m is None:
                    assert v is None, (prefix, name, field, t)
                else:
                    assert joint_names(m) == names
                    assert dumped_float(v) == m[f"{field}[{i}]"], (prefix, name, field, t)


@pytest.mark.parametrize("name", GOLDEN_TRIALS)
def test_read_trial_is_the_dumped_log_tick_by_tick(name, golden_dumps):
    df = graspcue.read_trial(GOLDEN / name)
    d = parse_dump(golden_dumps[name], TOPICS)
    slave = d["/slave/joint_states"]
    # One row per slave joint state, in log-time order, at the dumped log times.
    assert df.height == len(slave) > 1000
    assert df["log_time_nanos"].to_list() == [t for t, _ in slave]
    assert df["t_secs"].to_list() == [t * 1e-9 for t, _ in slave]
    assert set(df["trial"].to_list()) == {name}
    check_joints(df, "slave", slave)
    assert [c for c in df.columns if c.startswith("slave_")][:3] == [
        "slave_panda_joint1_position",
        "slave_panda_joint1_velocity",
        "slave_panda_joint1_effort",
    ]
    master = d["/master/joint_states"]
    assert master, "the golden trials have a Panda master"
    check_joints(df, "master", master)
    assert df["master_panda_joint1_position"].null_count() == df.height - len(master)

    # The cue of each tick, null where the tick has none.
    cues = {t: f for t, f in d["/cue"]}
    rows = df.to_dicts()
    assert sum(r["f"] is not None for r in rows) == len(cues) > 0
    scalar = ["f", "alpha", "d_e_m", "d_u_m"]
    for r in rows:
        c = cues.get(r["log_time_nanos"])
        if c is None:
            assert r["alpha"] is None and r["zone"] is None and r["cue_fx_n"] is None
            continue
        for k in scalar:
            # The log says -1 for "no such grasp"; the table says infinity.
            expected = c[k] if k in ("f", "alpha") or c[k] != "-1.000000" else "inf"
            got = "inf" if r[k] == math.inf else dumped_float(r[k])
            assert got == expected, (name, k, r["log_time_nanos"])
        assert str(r["zone"]) == c["zone"]
        assert str(r["target_grasp"]) == c["target_grasp"]
        for i, axis in enumerate(["fx_n", "fy_n", "fz_n", "tx_nm", "ty_nm", "tz_nm"]):
            assert dumped_float(r[f"cue_{axis}"]) == c[f"cue_shaped[{i}]"]
        for j in range(7):
            assert (
                dumped_float(r[f"informative_torque_{j + 1}_nm"])
                == c[f"informative_torques_nm[{j}]"]
            )

    # HG-1's online H: the last /cost of the hand's grasp (grasp_index -1) at or before the
    # tick, on the ticks with a cue; no H for the other policies.
    online = [(t, f["cost_h"]) for t, f in d["/cost"] if f["grasp_index"] == "-1" and t > 0]
    if "p2" in name:
        # HG-1 updates at the seed's 5 Hz over the reach: every 0.2 s of the cues' span (the
        # update at t = 0 is left out above; the grasp as made is evaluated once more after
        # the last cue).
        cue_ts = [t for t, _ in d["/cue"]]
        updates = [t for t, _ in online if t <= cue_ts[-1]]
        assert len(updates) == (cue_ts[-1] - cue_ts[0]) // 200_000_000 > 30
        assert all(b - a == 200_000_000 for a, b in zip(updates, updates[1:]))
        k, h = 0, None
        for r in rows:
            while k < len(online) and online[k][0] <= r["log_time_nanos"]:
                h = online[k][1]
                k += 1
            if r["f"] is None or h is None:
                assert r["cost_h"] is None
            else:
                assert dumped_float(r["cost_h"]) == h
    else:
        assert df["cost_h"].null_count() == df.height

    # The phase: the operator's intent at its own ticks, until the grasp.
    grasp_t = next(t for t, f in d["/trial/events"] if unquote(f["kind"]) == "grasp")
    phase_at = {r["log_time_nanos"]: r["phase"] for r in rows}
    checked = 0
    for t, f in d["/operator/intent"]:
        if t < grasp_t:
            p = unquote(f["phase"])
            assert phase_at[t] == (p if p in ("start", "approach") else "reach"), t
            checked += 1
    assert checked > 100
    assert {phase_at[t] for t in phase_at if t > grasp_t} <= {"closing", "post_grasp"}
    assert "post_grasp" in set(phase_at.values())


def test_the_tcp_pose_is_forward_kinematics_of_the_logged_joints():
    df = graspcue.read_trial(GOLDEN / "task1-p7-seed18.mcap")
    for i in range(0, df.height, df.height // 5):
        r = df.row(i, named=True)
        q = [r[f"slave_panda_joint{j}_position"] for j in range(1, 8)]
        run = cli("robot", "--q", ",".join(repr(x) for x in q), "--json")
        assert run.code == 0, run.err
        tcp = json.loads(run.out)["tcp"]
        assert [r["tcp_x_m"], r["tcp_y_m"], r["tcp_z_m"]] == tcp["position"]
        quat = [r["tcp_qx"], r["tcp_qy"], r["tcp_qz"], r["tcp_qw"]]
        dot = sum(a * b for a, b in zip(quat, tcp["quaternion_xyzw"]))
        assert abs(abs(dot) - 1.0) < 1e-12, (quat, tcp["quaternion_xyzw"])


def csv_value(text: str, dtype: pl.DataType):
    if text == "":
        return None
    if dtype == pl.Boolean:
        return {"true": True, "false": False}[text]
    if dtype.is_float():
        return float(text)
    if dtype.is_integer():
        return int(text)
    return text


def test_read_study_is_analyzes_trial_table(tmp_path):
    run = cli("analyze", GOLDEN, "--out", tmp_path / "report")
    assert run.code == 0, run.err
    with open(tmp_path / "report" / "tables" / "trials.csv", newline="") as f:
        table = list(csv.reader(f))
    df = graspcue.read_study(GOLDEN)
    header, body = table[0], table[1:]
    assert df.columns == header
    assert df.height == len(body) == len(GOLDEN_TRIALS)
    for row, csv_row in zip(df.iter_rows(named=True), body):
        for col, text in zip(header, csv_row):
            assert row[col] == csv_value(text, df.schema[col]), (row["trial"], col)
    assert sorted(df["trial"].to_list()) == sorted(GOLDEN_TRIALS)
    # A list of files gives the same table.
    files = graspcue.read_study([GOLDEN / n for n in GOLDEN_TRIALS])
    assert files.equals(df)


def test_read_study_warns_of_a_file_it_skips(tmp_path):
    shutil.copy(GOLDEN / GOLDEN_TRIALS[1], tmp_path)
    (tmp_path / "junk.mcap").write_bytes(b"not a log at all")
    with pytest.warns(graspcue.GraspcueWarning, match="junk.mcap"):
        df = graspcue.read_study(tmp_path)
    assert df["trial"].to_list() == [GOLDEN_TRIALS[1]]


CLASS = {"0": "desired", "1": "undesired", "255": "unknown"}


@pytest.mark.parametrize("name", [GOLDEN_GRASPS, "task1-p7-seed18.mcap"])
def test_read_pool_is_the_dumped_ranking(name, golden_dumps):
    pool = graspcue.read_pool(GOLDEN / name)
    ranking = parse_dump(golden_dumps[name], ["/grasps/ranking"])["/grasps/ranking"]
    f = ranking[0][1]
    n = int(f["candidates.len"])
    assert pool.height == n > 5
    assert pool.columns[:10] == [
        "index", "object", "part", "score_r", "score_r_prime", "cost_h", "class",
        "collides", "reachable", "selected",
    ]
    for i, r in enumerate(pool.iter_rows(named=True)):
        c = lambda k: f[f"candidates[{i}].{k}"]  # noqa: E731
        assert str(r["index"]) == c("index")
        assert r["object"] == unquote(c("object"))
        for k in ["score_r", "score_r_prime", "cost_h"]:
            assert dumped_float(r[k]) == c(k), (i, k)
        assert r["class"] == CLASS[c("grasp_class")]
        for k in ["collides", "reachable", "selected"]:
            assert str(r[k]).lower() == c(k), (i, k)
        for axis in "xyz":
            assert dumped_float(r[f"base_{axis}_m"]) == c(f"pose_base.position.{axis}")
            assert dumped_float(r[f"object_{axis}_m"]) == c(f"pose_object.position.{axis}")
        for axis in "xyzw":
            assert dumped_float(r[f"object_q{axis}"]) == c(f"pose_object.orientation.{axis}")
        assert dumped_float(r["opening_m"]) == c("opening_m")
    assert pool["selected"].sum() == 1
    assert set(pool["class"]) <= {"desired", "undesired", "unknown"}


def truncated_copy(tmp_path, name, fraction=0.6):
    data = (GOLDEN / name).read_bytes()
    out = tmp_path / f"cut-{name}"
    out.write_bytes(data[: int(len(data) * fraction)])
    return out


def test_a_damaged_log_raises_with_dumps_message_unless_allowed(tmp_path):
    cut = truncated_copy(tmp_path, "task2-p1-seed2.mcap")
    dump = cli("dump", cut)
    assert dump.code == 3
    # dump's stderr: "<file>: damaged: <damage>" then "error: <file> is damaged".
    damaged_line = dump.err[: dump.err.index("\nerror: ")]
    with pytest.raises(graspcue.ChecksFailedError) as e:
        graspcue.read_trial(cut)
    assert str(e.value) == damaged_line
    assert e.value.exit_code == 3
    with pytest.raises(graspcue.ChecksFailedError, match="damaged"):
        graspcue.read_pool(cut)
    whole = graspcue.read_trial(GOLDEN / "task2-p1-seed2.mcap")
    part = graspcue.read_trial(cut, allow_damage=True)
    assert 0 < part.height < whole.height
    # What survived is the intact log's first ticks (the last one may have lost its cue to
    # the cut: a tick's messages are written one after the other).
    assert part["log_time_nanos"].to_list() == whole["log_time_nanos"].to_list()[: part.height]
    n = part.height - 1
    assert part.head(n).drop("trial").equals(whole.head(n).drop("trial"))
    assert set(part["trial"]) == {cut.name}


def test_unreadable_files_raise_the_clis_error(tmp_path):
    missing = tmp_path / "missing.mcap"
    # Each function against the command that reads a log the same way.
    for f, command in [
        (graspcue.read_trial, "dump"),
        (graspcue.read_pool, "dump"),
        (graspcue.info, "info"),
        (graspcue.verify, "verify"),
    ]:
        run = cli(command, missing)
        assert run.code == 1, run.err
        with pytest.raises(graspcue.GraspcueError) as e:
            f(missing)
        assert str(e.value) == run.error, f
        assert str(missing) in str(e.value)
        assert e.value.exit_code == 1
        assert not isinstance(e.value, graspcue.UsageError)


def test_a_grasp_log_is_not_a_trial():
    with pytest.raises(graspcue.GraspcueError, match="not a trial log"):
        graspcue.read_trial(GOLDEN / GOLDEN_GRASPS)
