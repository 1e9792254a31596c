"""--log mcap and the CSV's units: each MCAP file read back with the mcap reader, every channel's values
against the CSV written by the same run (the CSV is printed with %.17g: the same doubles), one message
per CSV row, increasing timestamps, the schemas valid JSON Schema and every message valid under its
schema; the units beside the CSV against spec.json; bad --log values and a missing mcap refused."""
import csv
import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

mcap_reader = pytest.importorskip("mcap.reader")

from auvpolar import cli  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SPEC = json.loads((ROOT / "generated" / "spec.json").read_text())
SATURATION = ["--set", "tau_u_max=100", "--set", "tau_v_max=100", "--set", "tau_r_max=10"]
# typed here, not read from logs.py: what Foxglove Studio and PlotJuggler are to see
ALL_TOPICS = {"/pose", "/twist", "/wrench/commanded", "/wrench/applied", "/polar", "/lyapunov"}
SCHEMA_NAMES = {"/pose": "foxglove.PoseInFrame", "/twist": "auvpolar.Twist", "/wrench/commanded": "auvpolar.Wrench",
                "/wrench/applied": "auvpolar.Wrench", "/polar": "auvpolar.Polar", "/lyapunov": "auvpolar.Lyapunov"}


def run(*argv):
    return cli.main([str(a) for a in argv])


def read_csv(path):
    with open(path, newline="") as fh:
        header = next(csv.reader(fh))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, j] for j, name in enumerate(header)}


def read_mcap(path):
    """({topic: schema dict}, {topic: channel}, {topic: [message record, decoded JSON]}, {name: metadata})."""
    with open(path, "rb") as fh:
        reader = mcap_reader.make_reader(fh)
        summary = reader.get_summary()
        schemas, channels, messages = {}, {}, {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            schemas[channel.topic] = (schema.name, json.loads(schema.data))
            channels[channel.topic] = channel
            messages.setdefault(channel.topic, []).append((message, json.loads(message.data)))
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    counts = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
    assert counts == {t: len(m) for t, m in messages.items()}
    names = [s.name for s in summary.schemas.values()]
    assert len(names) == len(set(names))                 # one schema per name, the two wrenches share theirs
    return schemas, channels, messages, metadata


def _check_structurally(schema, value, where="message"):
    """A JSON Schema subset (type, properties, required, minimum, maximum), when jsonschema is missing."""
    kinds = schema.get("type")
    kinds = [kinds] if isinstance(kinds, str) else kinds
    ok = {"object": lambda v: isinstance(v, dict), "string": lambda v: isinstance(v, str),
          "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
          "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool), "null": lambda v: v is None}
    assert any(ok[k](value) for k in kinds), f"{where}: {value!r} is not {kinds}"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        assert schema.get("minimum", -math.inf) <= value <= schema.get("maximum", math.inf), where
    if isinstance(value, dict):
        assert set(schema.get("required", ())) <= set(value), where
        for k, sub in schema.get("properties", {}).items():
            if k in value:
                _check_structurally(sub, value[k], f"{where}.{k}")


def validator(schema):
    """A function validating one message against `schema`, the schema checked first."""
    if importlib.util.find_spec("jsonschema") is None:
        def walk(s):
            assert isinstance(s, dict) and "type" in s
            for sub in s.get("properties", {}).values():
                walk(sub)
        walk(schema)
        return lambda value: _check_structurally(schema, value)
    import jsonschema
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    return cls(schema).validate


def check_against_csv(mcap_path, csv_path, *, commanded):
    """Every channel of the MCAP file against the CSV; returns the topics and the metadata."""
    c = read_csv(csv_path)
    n = len(c["t"])
    schemas, channels, messages, metadata = read_mcap(mcap_path)
    expected_topics = ALL_TOPICS - (set() if commanded else {"/wrench/commanded"})
    assert set(messages) == expected_topics
    ns = np.round(c["t"] * 1e9).astype(np.int64)
    for topic, records in messages.items():
        name, schema = schemas[topic]
        assert name == SCHEMA_NAMES[topic] and schema["title"] == name
        validate = validator(schema)
        assert len(records) == n, topic
        times = np.array([m.log_time for m, _ in records])
        assert np.all(np.diff(times) > 0), topic
        assert np.array_equal(times, ns) and all(m.publish_time == m.log_time for m, _ in records)
        assert [m.sequence for m, _ in records] == list(range(n))
        for m, body in records:
            validate(body)
            if "timestamp" in body:
                assert body["timestamp"]["sec"] * 10**9 + body["timestamp"]["nsec"] == m.log_time
        got = [body for _, body in records]

        def col(path, got=got):
            out = []
            for body in got:
                for key in path.split("."):
                    body = body[key]
                out.append(body)
            return np.array(out, dtype=float)

        if topic == "/pose":
            assert {b["frame_id"] for b in got} == {"world"}
            assert np.array_equal(col("pose.position.x"), c["x"]) and np.array_equal(col("pose.position.y"), c["y"])
            assert not col("pose.position.z").any() and not col("pose.orientation.x").any()
            assert not col("pose.orientation.y").any()
            # the yaw psi as a quaternion about z, and back
            assert np.allclose(col("pose.orientation.z"), np.sin(c["psi"] / 2), rtol=0, atol=1e-15)
            assert np.allclose(col("pose.orientation.w"), np.cos(c["psi"] / 2), rtol=0, atol=1e-15)
            back = 2 * np.arctan2(col("pose.orientation.z"), col("pose.orientation.w"))
            assert np.allclose(np.angle(np.exp(1j * (back - c["psi"]))), 0, atol=1e-12)
        elif topic == "/twist":
            assert {b["frame_id"] for b in got} == {"body"}
            assert np.array_equal(col("linear.x"), c["u"]) and np.array_equal(col("linear.y"), c["v"])
            assert np.array_equal(col("angular.z"), c["r"])
            assert not col("linear.z").any() and not col("angular.x").any() and not col("angular.y").any()
        elif topic.startswith("/wrench/"):
            assert np.array_equal(col("force.x"), c["tau_u"]) and np.array_equal(col("force.y"), c["tau_v"])
            assert np.array_equal(col("torque.z"), c["tau_r"])
            assert not col("force.z").any() and not col("torque.x").any() and not col("torque.y").any()
        elif topic == "/polar":
            assert set(got[0]) == {"e", "theta", "phi"}
            for k in ("e", "theta", "phi"):
                assert np.array_equal(col(k), c[k]), k
        else:
            assert set(got[0]) == {"V", "V_dot"}
            assert np.array_equal(col("V"), c["V"]) and np.array_equal(col("V_dot"), c["V_dot"])
    units = json.loads(channels["/polar"].metadata["units"])
    assert units == {"e": "m", "theta": "rad", "phi": "rad"}
    return set(messages), metadata["auvpolar"]


def spec_units():
    """The CSV's units as spec.json declares them (the chart's coordinates for e, theta, phi)."""
    model = SPEC["model"]
    polar = {c["name"]: c["unit"] for chart in SPEC["charts"].values() if chart.get("singular")
             for c in chart["coordinates"]}
    return {"t": "s", **{s["name"]: s["unit"] for s in model["states"]},
            **{k: polar[k] for k in ("e", "theta", "phi")}, **{f["name"]: f["unit"] for f in model["forces"]},
            "V": "mixed", "V_dot": "mixed/s"}


def test_ideal_runs_log_both_wrenches_as_the_csv_has_them(tmp_path):
    out = tmp_path / "o"
    assert run("simulate", "--law", "paper,cartesian", "--t-final", "1.005", "--no-plots", "--no-progress",
               "--log", "mcap", "--out", out) == 0
    entry = json.loads((out / "manifest.json").read_text())["entries"]["simulate"]
    for law in ("paper", "cartesian"):
        names = {f"trajectory_{law}.csv", f"trajectory_{law}.units.json", f"trajectory_{law}.mcap"}
        assert names <= set(entry["files"])
        _, meta = check_against_csv(out / f"trajectory_{law}.mcap", out / f"trajectory_{law}.csv", commanded=True)
        assert meta["law"] == law and meta["plant"] == "ideal" and meta["csv"] == f"trajectory_{law}.csv"
        _, _, messages, _ = read_mcap(out / f"trajectory_{law}.mcap")
        assert [b for _, b in messages["/wrench/commanded"]] == [b for _, b in messages["/wrench/applied"]]
    # the same run without mcap: no MCAP left behind, the manifest's old one removed
    assert run("simulate", "--law", "paper,cartesian", "--t-final", "1.005", "--no-plots", "--no-progress",
               "--out", out) == 0
    assert not list(out.glob("*.mcap")) and (out / "trajectory_paper.units.json").is_file()


def test_a_truth_run_logs_the_applied_wrench_only(tmp_path):
    out = tmp_path / "o"
    assert run("simulate", "--law", "paper", "--t-final", "20", "--sample-dt", "0.05", "--no-plots", "--no-progress",
               *SATURATION, "--log", "csv,mcap", "--out", out) == 0
    topics, meta = check_against_csv(out / "trajectory.mcap", out / "trajectory.csv", commanded=False)
    assert "/wrench/commanded" not in topics and meta["plant"] == "truth" and meta["status"] == "arrived"
    _, _, messages, _ = read_mcap(out / "trajectory.mcap")
    force = np.array([b["force"]["x"] for _, b in messages["/wrench/applied"]])
    assert np.abs(force).max() <= 100 and np.isclose(np.abs(force), 100).any()     # saturated at the limit


def test_the_units_beside_the_csv_are_the_specs(tmp_path):
    out = tmp_path / "o"
    assert run("simulate", "--law", "paper", "--t-final", "0.5", "--no-plots", "--no-progress", "--out", out) == 0
    doc = json.loads((out / "trajectory.units.json").read_text())
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert doc["csv"] == "trajectory.csv" and list(doc["units"]) == header
    assert doc["units"] == spec_units()
    pd = pytest.importorskip("pandas")
    df = pd.read_csv(out / "trajectory.csv")          # the header is the names, every row data
    assert list(df.columns) == header and len(df) == 51 and df["t"].iloc[-1] == 0.5


@pytest.mark.parametrize("value", ["mcp", "csv,", "", "CSV"])
def test_a_bad_log_value_is_refused_naming_the_option(tmp_path, capsys, value):
    out = tmp_path / "o"
    assert run("simulate", "--law", "paper", "--t-final", "0.1", "--no-plots", "--log", value, "--out", out) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("auvpolar simulate: error: --log: unknown ") and "csv, mcap" in err
    assert not out.exists()
    assert run("campaign", "--law", "paper", "--samples", "2", "--log", value, "--out", out) == 2
    assert "--log: unknown" in capsys.readouterr().err and not out.exists()


def test_a_missing_mcap_names_the_extra(tmp_path, capsys, monkeypatch):
    find = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "mcap" else find(name, *a))
    out = tmp_path / "o"
    for argv in (["simulate", "--law", "paper", "--t-final", "0.1", "--no-plots"],
                 ["campaign", "--law", "paper", "--samples", "2"]):
        assert run(*argv, "--log", "csv,mcap", "--out", out) == 2
        err = capsys.readouterr().err
        assert "--log: mcap needs the mcap package" in err and "pip install 'auvpolar[logs]'" in err
        assert not out.exists()
    assert run("simulate", "--law", "paper", "--t-final", "0.1", "--no-plots", "--no-progress", "--out", out) == 0


def test_campaign_log_is_refused_with_sweep(tmp_path, capsys):
    out = tmp_path / "o"
    assert run("campaign", "--law", "paper", "--samples", "2", "--sweep", "current=0:0.2:2", "--log", "mcap",
               "--out", out) == 2
    assert "--log: logs one campaign's trajectories" in capsys.readouterr().err and not out.exists()


def test_campaign_logs_are_its_rows_trajectories(tmp_path):
    """The logged trajectories against the Parquet rows of the same indices, computed here by the C batch."""
    pytest.importorskip("pyarrow")
    from campaign_util import direct

    from auvpolar.campaign import config, trajectories
    cfg = config.build(None, ["t_final=5", "sample_dt=0.05", "tau_u_max=2", "tau_v_max=2", "tau_r_max=1"],
                       laws="paper",
                       samples=4, vary=["e0=log:0.5:3", "theta0=uniform:-pi:pi"], mismatch=0.2, seed=3,
                       conditions="ideal,saturation", chunk=4)
    out = tmp_path / "camp"
    out.mkdir()
    written = trajectories.write(out, cfg, ("csv", "mcap"))
    assert len(written) == 2 * 3 * 3                          # 2 conditions x 3 runs x (csv, units, mcap)
    rows = direct(cfg).to_pylist()
    for cond in ("ideal", "saturation"):
        for i in range(3):
            stem = out / "logs" / f"paper__{cond}__{i}"
            topics, meta = check_against_csv(stem.with_suffix(".mcap"), stem.with_suffix(".csv"), commanded=False)
            assert meta["condition"] == cond and meta["index"] == str(i) and meta["campaign"] == cfg.spec_hash
            row = next(r for r in rows if r["condition"] == cond and r["index"] == i)
            c = read_csv(stem.with_suffix(".csv"))
            assert c["t"][-1] == pytest.approx(row["t_end"], abs=1e-12)
            assert c["e"][-1] == pytest.approx(row["e_end"], rel=1e-12)
            assert c["x"][0] == row["start_x"] and c["y"][0] == row["start_y"]
            # the peak over every step, the CSV's at the samples: at the limit when saturated
            assert np.abs(c["tau_u"]).max() <= row["peak_tau_u"] * (1 + 1e-12)
            if cond == "saturation":
                assert np.abs(c["tau_u"]).max() == row["peak_tau_u"] == 2
            assert json.loads(stem.with_suffix(".units.json").read_text())["units"] == spec_units()


@pytest.mark.slow          # tests/slow_tests.py
def test_campaign_log_end_to_end(tmp_path):
    out = tmp_path / "camp"
    assert run("campaign", "--law", "paper", "--samples", "2", "--vary", "e0=log:0.5:3", "--conditions", "ideal",
               "--set", "t_final=2", "--workers", "1", "--no-plots", "--no-progress", "--log", "mcap",
               "--out", out) == 0
    assert sorted(p.name for p in (out / "logs").iterdir()) == ["paper__ideal__0.mcap", "paper__ideal__1.mcap"]
    _, _, messages, meta = read_mcap(out / "logs" / "paper__ideal__0.mcap")
    assert set(messages) == ALL_TOPICS - {"/wrench/commanded"} and meta["auvpolar"]["plant"] == "truth"
    assert "csv" not in meta["auvpolar"]        # --log mcap alone: no CSV to name
