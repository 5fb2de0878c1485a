"""``./avrd replay``: a bag's recorded inputs fed to fresh nodes give back the recorded outputs, bit for bit.

The bit-identity is the contract that makes a replay with ``--set`` meaningful: with unchanged parameters every
replayed output (and every other topic of the new bag) equals the recorded one, so whatever differs after ``--set``
is the change's doing. Bad bags and bad arguments are refused with exit status 2 and one line, before anything is
written; a replay that cannot finish keeps its bag and exits 1.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

from avrd_common import topics as tp

pytestmark = pytest.mark.ros


def _scenario(*overrides: str):
    from avrd_bringup import scenario

    return scenario.load("short_oracle", list(overrides))


def _record(path, *overrides: str):
    from avrd_bringup import runner

    result = runner.run(_scenario(*overrides), mode="single", bag_dir=path)
    assert not result.aborted, result
    return path


@pytest.fixture(scope="module")
def oracle_bag(tmp_path_factory):
    """short_oracle: oracle guidance, filters and vision running; 77 cycles."""
    return _record(tmp_path_factory.mktemp("oracle") / "bag")


@pytest.fixture(scope="module")
def paper_bag(tmp_path_factory):
    """short_oracle with the paper guidance: guidance reads the measurement and both estimates."""
    return _record(tmp_path_factory.mktemp("paper") / "bag", "guidance_mode=paper")


def _replay(bag, out, nodes=None, overrides=()):
    from avrd_bringup import replay as rp
    from avrd_bringup.assembly import node_parameter
    from avrd_common.wiring import Wiring

    recorded = rp.load_bag(bag)
    scenario, doc, notes = rp.read_scenario(recorded, list(overrides))
    names = rp.parse_nodes(nodes, Wiring.of(node_parameter(scenario)))
    return rp.replay(rp.make_plan(recorded, scenario, names, list(overrides), doc, notes), out)


def _topics(bag_dir) -> dict[str, list[tuple[int, bytes]]]:
    from mcap.reader import make_reader

    from avrd_bringup.bagread import mcap_file

    out: dict[str, list] = {}
    with open(mcap_file(bag_dir), "rb") as fh:
        for _schema, channel, message in make_reader(fh).iter_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append((message.log_time, message.data))
    return out


def test_a_run_stores_its_scenario_next_to_the_mcap(oracle_bag):
    from avrd_bringup.assembly import node_parameter
    from avrd_bringup.scenario import from_mapping

    doc = json.loads((oracle_bag / "scenario.json").read_text())
    assert doc["format"] == "avrd-scenario/1"
    assert from_mapping(doc["scenario"]) == _scenario(), "the scenario as loaded round-trips through the file"
    assert doc["assembled"] == json.loads(json.dumps(node_parameter(_scenario()))), "and so do the nodes' parameter"
    assert not list(oracle_bag.glob(".*.tmp")), "written atomically: no temporary file left"


def test_replayed_filters_are_bit_identical_and_the_new_bag_is_the_recorded_one(oracle_bag, tmp_path):
    result = _replay(oracle_bag, tmp_path / "out")
    assert not result.failed, result.error
    assert result.nodes == [tp.POSITION, tp.ATTITUDE], "default: the filters of the bag's graph"
    for topic in (tp.POSITION_ESTIMATE, tp.ATTITUDE_ESTIMATE):
        e = result.topics[topic]
        assert e["bit_identical"] and e["identical"] == e["recorded"] == e["replayed"] == result.cycles > 50, e
    assert result.bit_identical and result.mcap.endswith(".mcap")
    # not only the estimates: every topic of the new bag holds the recorded bytes at the recorded log times
    old, new = _topics(oracle_bag), _topics(tmp_path / "out")
    assert sorted(old) == sorted(new)
    for topic in old:
        if topic == "/tf":  # re-packed from two topics: same messages, same-stamp pairs in either order
            assert sorted(old[topic]) == sorted(new[topic])
        else:
            assert old[topic] == new[topic], topic
    doc = json.loads((tmp_path / "out" / "scenario.json").read_text())
    assert doc["replay"]["nodes"] == [tp.POSITION, tp.ATTITUDE] and doc["replay"]["of"] == str(oracle_bag)


def test_a_bag_with_the_rf_aid_and_accelerometers_replays_the_position_filter_bit_for_bit(tmp_path):
    """The position filter gates on the RF and accelerometer samples when they run (issue 13): replay feeds them."""
    bag = _record(tmp_path / "aux", "sensors.rf.enabled=true", "sensors.accelerometer.enabled=true",
                  "estimation.position.rf_fusion=always", "run.time_limit_s=40")
    result = _replay(bag, tmp_path / "out", nodes="position_filter")
    assert not result.failed, result.error
    e = result.topics[tp.POSITION_ESTIMATE]
    assert e["bit_identical"] and e["identical"] == e["recorded"] == result.cycles > 20, e


@pytest.mark.slow
def test_every_replayable_node_at_once_is_bit_identical(paper_bag, tmp_path):
    """Vision, both filters and the paper guidance, their outputs feeding each other live, the truth from the bag."""
    result = _replay(paper_bag, tmp_path / "out", nodes="vision,position_filter,attitude_filter,guidance")
    assert not result.failed, result.error
    assert {tp.MEASUREMENT, tp.CENTROIDS, tp.POSITION_ESTIMATE, tp.ATTITUDE_ESTIMATE, tp.THRUSTER_COMMAND,
            tp.GUIDANCE_STATUS} <= set(result.topics)
    assert result.bit_identical, {t: e["identical"] for t, e in result.topics.items()}


def test_guidance_alone_reads_the_recorded_estimates(paper_bag, tmp_path):
    result = _replay(paper_bag, tmp_path / "out", nodes="guidance")
    assert result.bit_identical and result.topics[tp.THRUSTER_COMMAND]["commands_changed"] == 0


def test_set_changes_the_estimates_and_the_summary_says_how_much(oracle_bag, tmp_path):
    result = _replay(oracle_bag, tmp_path / "out", overrides=["estimation.position.q_position_m2=1.0",
                                                              "target.tumble_rate_deg_h=500"])
    assert not result.failed, result.error
    pos, att = result.topics[tp.POSITION_ESTIMATE], result.topics[tp.ATTITUDE_ESTIMATE]
    assert not pos["bit_identical"] and pos["mean_abs_delta_position_m"] > 0
    assert pos["nis_mean"][0] != pos["nis_mean"][1]
    assert len(pos["rms_error_vs_truth_m"]) == 2 and pos["measurements_used"][1] > 0
    assert att["bit_identical"], "the attitude filter does not read the position filter's Q"
    assert any("target.tumble_rate_deg_h=500" in n and "changes nothing" in n for n in result.notes), result.notes
    doc = json.loads((tmp_path / "out" / "scenario.json").read_text())
    assert doc["scenario"]["estimation"]["position"]["q_position_m2"] == 1.0, "the new bag replays as it was made"


def test_a_node_that_raises_fails_the_replay_and_keeps_a_readable_bag(oracle_bag, tmp_path, monkeypatch):
    from avrd_bringup import replay as rp
    from avrd_estimation.core.position_filter import PositionFilterStage

    real = PositionFilterStage.step

    def step(self, inputs):
        if inputs.measurement.cycle == 5:
            raise FloatingPointError("injected at cycle 5")
        return real(self, inputs)

    monkeypatch.setattr(PositionFilterStage, "step", step)
    result = _replay(oracle_bag, tmp_path / "out", nodes="position_filter")
    assert result.failed and "injected at cycle 5" in result.error and not result.topics
    partial = rp.load_bag(tmp_path / "out")
    assert [m.cycle for m in partial.topic(tp.POSITION_ESTIMATE)] == [0, 1, 2, 3, 4]


# --- bad input: exit 2, one line, nothing written ---------------------------------------------------------------


def _main(capsys, *args) -> tuple[int, str]:
    from avrd_bringup.cli import main

    rc = main(["replay", *map(str, args)])
    return rc, capsys.readouterr().err


def _rewrite(src, dst, transform) -> None:
    """A copy of bag ``src`` whose messages per topic are ``transform(topic, [(log_time, data), ...])``."""
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer

    from avrd_bringup.recorder import avrd_typestore

    store = avrd_typestore()
    with Reader(src) as reader, Writer(dst, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        rows: dict[str, list] = {}
        types = {}
        for conn, t, data in reader.messages():
            rows.setdefault(conn.topic, []).append((t, data))
            types[conn.topic] = conn.msgtype
        for topic, msgs in rows.items():
            kept = transform(topic, msgs)
            if kept:
                conn = writer.add_connection(topic, types[topic], typestore=store)
                for t, data in kept:
                    writer.write(conn, t, data)
    shutil.copy(src / "scenario.json", dst / "scenario.json")


def _bad_bags(src, root):
    """name → (bag path, what the one-line refusal must name)."""
    cases = {}
    cases["missing"] = (root / "nope", "no such bag directory")
    (root / "file.txt").write_text("not a bag")
    cases["file"] = (root / "file.txt", "not a bag")
    (root / "empty").mkdir()
    cases["empty"] = (root / "empty", "found 0")
    cut = root / "cut"
    shutil.copytree(src, cut)
    mcap = next(cut.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    cases["truncated"] = (cut, "truncated or corrupt MCAP")
    noscen = root / "noscen"
    shutil.copytree(src, noscen)
    (noscen / "scenario.json").unlink()
    cases["no scenario"] = (noscen, "no scenario.json")
    badscen = root / "badscen"
    shutil.copytree(src, badscen)
    (badscen / "scenario.json").write_text('{"format": "avrd-scenario/1", "scenario": {"seed": -1}}')
    cases["bad scenario"] = (badscen, "seed")
    _rewrite(src, root / "nomeas", lambda topic, msgs: [] if topic == tp.MEASUREMENT else msgs)
    cases["no measurements"] = (root / "nomeas", f"no {tp.MEASUREMENT} messages, which position_filter_node needs")
    _rewrite(src, root / "twice", lambda topic, msgs: msgs + msgs[-1:] if topic == tp.THRUSTER_COMMAND else msgs)
    cases["a cycle twice"] = (root / "twice", f"{tp.THRUSTER_COMMAND} does not hold one message per cycle")
    return cases


BAD_BAGS = ["missing", "file", "empty", "truncated", "no scenario", "bad scenario", "no measurements",
            "a cycle twice"]


@pytest.fixture(scope="module")
def bad_bags(oracle_bag, tmp_path_factory):
    return _bad_bags(oracle_bag, tmp_path_factory.mktemp("bad"))


@pytest.mark.parametrize("case", BAD_BAGS)
def test_a_bad_bag_is_refused_with_exit_2_and_one_line(bad_bags, tmp_path, capsys, case):
    bag, says = bad_bags[case]
    rc, err = _main(capsys, bag, "--bag", tmp_path / "out")
    assert rc == 2 and says in err and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()


def test_a_topic_of_the_wrong_type_is_refused(oracle_bag, tmp_path, capsys):
    from rosbags.rosbag2 import StoragePlugin, Writer

    from avrd_bringup.recorder import avrd_typestore

    store = avrd_typestore()
    bag = tmp_path / "wrong"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(tp.MEASUREMENT, "std_msgs/msg/String", typestore=store)
        writer.write(conn, 0, store.serialize_cdr(store.types["std_msgs/msg/String"](data="hi"),
                                                  "std_msgs/msg/String"))
    shutil.copy(oracle_bag / "scenario.json", bag / "scenario.json")
    rc, err = _main(capsys, bag, "--bag", tmp_path / "out")
    assert rc == 2 and "has type std_msgs/msg/String" in err and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args, says", [
    (["--nodes", "sim"], "sim cannot be replayed"),
    (["--nodes", "kalman"], "unknown node 'kalman'"),
    (["--set", "estimation.position.gate_probability=2"], "estimation.position.gate_probability"),
    (["--set", "estimation.position.no_such_key=1"], "estimation.position.no_such_key"),
    (["--nodes", "attitude_filter", "--set", "estimation.attitude.enabled=false"], "not in this scenario's graph"),
])
def test_bad_arguments_are_refused_with_exit_2_and_one_line(oracle_bag, tmp_path, capsys, args, says):
    rc, err = _main(capsys, oracle_bag, "--bag", tmp_path / "out", *args)
    assert rc == 2 and says in err and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()


def test_an_existing_output_bag_is_refused(oracle_bag, tmp_path, capsys):
    (tmp_path / "out").mkdir()
    rc, err = _main(capsys, oracle_bag, "--bag", tmp_path / "out")
    assert rc == 2 and "already exists" in err and not any((tmp_path / "out").iterdir())


@pytest.mark.slow
def test_the_command_line_end_to_end(tmp_path):
    """./avrd run then ./avrd replay BAG --json: the new bag lands under bags/, the last line is the JSON object."""
    env = dict(os.environ, AVRD_ROOT=str(tmp_path))

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "avrd_bringup.cli", *args], env=env, capture_output=True,
                              text=True, timeout=120)

    run = cli("run", "--scenario", "short_oracle", "--json")
    assert run.returncode == 0, run.stderr[-2000:]
    bag = json.loads(run.stdout.strip().splitlines()[-1])["bag"]
    r = cli("replay", bag, "--nodes", "position_filter", "--json")
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["bit_identical"] and out["nodes"] == [tp.POSITION] and out["out"].startswith(str(tmp_path / "bags"))
    assert out["mcap"].endswith(".mcap") and os.path.isfile(out["mcap"])
    text = cli("replay", out["mcap"], "--set", "estimation.position.gate_probability=0.6")  # the .mcap works too
    assert text.returncode == 0, text.stderr[-2000:]
    assert "mean |Δ position|" in text.stdout or "bit-identical to the recorded" in text.stdout, text.stdout
    assert "new bag" in text.stdout and ".mcap" in text.stdout
