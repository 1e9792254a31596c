"""auvpolar campaign in this process: the draws, the rows, determinism, the folder rules, bad input.
Real Dask (LocalCluster, worker processes) and real pyarrow; the cluster and kill tests are in
test_campaign_cluster.py."""
import json
import math
import socket
import time

import numpy as np
import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from campaign_util import rows as _rows
from campaign_util import same as _same

from auvpolar import cli, clib
from auvpolar.campaign import config, draws, engine, store

LAWS = "paper,corrected,cartesian"
VARY = ["e0=log:0.1:100", "theta0=uniform:-pi:pi"]
SHORT = ["t_final=4"]


def _cfg(samples=30, chunk_size=7, seed=1, laws=LAWS, conditions="ideal", overrides=SHORT, vary=VARY, mismatch=0.2):
    return config.build(None, overrides, laws=laws, samples=samples, vary=vary, mismatch=mismatch, seed=seed,
                        conditions=conditions, chunk=chunk_size)


def _campaign(tmp_path, name, workers, **kw):
    cfg = _cfg(**kw)
    out = tmp_path / name
    store.create(out, cfg)
    client = engine.connect(None, workers)
    try:
        engine.run(client, cfg, out, None, progress=False)
    finally:
        engine.close(client)
    return cfg, out


# ---- draws: a function of (seed, index) only

def test_draws_depend_only_on_seed_and_index():
    cfg = _cfg(samples=100)
    whole = draws.draw(cfg, np.arange(100, dtype=np.uint64))
    parts = [draws.draw(cfg, np.arange(lo, min(lo + 13, 100), dtype=np.uint64)) for lo in range(0, 100, 13)]
    shuffled = np.array([57, 3, 99, 0], dtype=np.uint64)
    picked = draws.draw(cfg, shuffled)
    for name in cfg.drawn:
        assert np.array_equal(whole[name], np.concatenate([p[name] for p in parts]))
        assert np.array_equal(picked[name], whole[name][shuffled.astype(int)])
    other = draws.draw(_cfg(samples=100, seed=2), np.arange(100, dtype=np.uint64))
    assert not np.any(other["e0"] == whole["e0"])


def test_draws_follow_their_distributions():
    """log-uniform e0 on [0.1, 100]: log10 e0 uniform on [-1, 2] (mean 0.5, variance 9/12); theta0 uniform
    on [-pi, pi]; the deltas uniform on [-0.2, 0.2]. 4000 draws: 5-sigma bounds on the means."""
    n = 4000
    cfg = _cfg(samples=n)
    d = draws.draw(cfg, np.arange(n, dtype=np.uint64))
    le = np.log10(d["e0"])
    assert le.min() >= -1 and le.max() < 2
    assert abs(le.mean() - 0.5) < 5 * math.sqrt(9 / 12 / n)
    assert abs(le.var() - 9 / 12) < 0.05
    assert d["theta0"].min() >= -math.pi and d["theta0"].max() < math.pi
    assert abs(d["theta0"].mean()) < 5 * math.pi / math.sqrt(3 * n)
    for name in config.delta_names():
        assert np.all(np.abs(d[name]) <= 0.2)
        assert abs(d[name].mean()) < 5 * 0.2 / math.sqrt(3 * n)
    # different inputs of one trajectory are not the same number
    assert abs(np.corrcoef(d["theta0"], le)[0, 1]) < 5 / math.sqrt(n)


# ---- rows

def test_rows_match_direct_single_runs(tmp_path):
    """A campaign's rows against clib.simulate (the single-trajectory run, not the batch) from a start
    computed here by hand from the drawn e0, theta0 and Section 4's phi0, u0, v0, r0."""
    cfg, out = _campaign(tmp_path, "c", 2, samples=12, chunk_size=5)
    rows = _rows(out).to_pylist()
    assert len(rows) == 36 and {r["law"] for r in rows} == set(cfg.laws)
    lib = clib.load()
    scn = cfg.scn()
    for r in rows[::5]:
        e, th = r["e0"], r["theta0"]
        s0 = [-e * math.cos(th), -e * math.sin(th), th - math.pi / 4, 3.0, 1.0, 2.0]   # Section 4: phi0 = -pi/4
        assert [r[f"start_{n}"] for n in "x y psi u v r".split()] == pytest.approx(s0, rel=1e-15, abs=1e-15)
        spec = lib.law(r["law"])
        one = lib.simulate(r["law"], s0, scn.p, [scn.gains[g] for g in spec.gain_names], None, t_final=scn.t_final,
                           dt=scn.dt, e_stop=scn.e_stop, sample_dt=scn.t_final, check_every=scn.check_every,
                           check_rtol=scn.check_rtol, method=scn.method, rtol=scn.rtol, atol=scn.atol_value)
        assert r["arrived"] == one.arrived
        if one.arrived:     # station keeping: the campaign's run goes on after the arrival, the single one stops
            assert r["t_arrival"] == pytest.approx(one.t_arrival, abs=1e-9)
            assert r["t_end"] == scn.t_final or r["status"] != "ok"
        else:
            assert r["t_end"] == pytest.approx(one.t_end, abs=1e-9)
            assert r["e_end"] == pytest.approx(one.e_end, rel=1e-9, abs=1e-12)
        assert r["status"] == {v: k.removeprefix("ERR_").lower() for k, v in clib.status().items()}[one.status]
        assert r["delta_m_u"] == 0.0             # the deltas apply only under mismatch


def test_same_rows_for_any_workers_and_chunking(tmp_path):
    _, one = _campaign(tmp_path, "one", 1, samples=60, chunk_size=7)
    _, two = _campaign(tmp_path, "two", 2, samples=60, chunk_size=50)
    a, b = _rows(one), _rows(two)
    assert a.num_rows == b.num_rows == 180
    assert _same(a, b)
    assert len(store.finished(one)) == 3 * 9 and len(store.finished(two)) == 3 * 2


# ---- the command line: folder rules and bad input

def _argv(out, *extra, samples="6", workers=("--workers", "1")):
    return ["campaign", "--law", LAWS, "--samples", samples, *sum((["--vary", v] for v in VARY), []),
            "--seed", "1", "--conditions", "ideal", "--set", "t_final=2", *workers, "--chunk", "4",
            "--no-progress", "--no-plots", "--out", str(out), *extra]


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


BAD = [
    (["--vary", "e0"], "--vary"),
    (["--vary", "e0=log:0:100"], "--vary"),
    (["--vary", "e0=log:-1:100"], "--vary"),
    (["--vary", "e0=normal:1:2"], "--vary"),
    (["--vary", "e0=uniform:5:1"], "--vary"),
    (["--vary", "e0=uniform:1:x"], "--vary"),
    (["--vary", "k3=uniform:1:2"], "--vary"),
    (["--vary", "x0=uniform:1:2"], "--vary"),          # the scenario's start is polar
    (["--vary", "e0=uniform:1:2", "--vary", "e0=log:1:2"], "--vary"),
    (["--samples", "0"], "--samples"),
    (["--samples", "-5"], "--samples"),
    (["--samples", "ten"], "--samples"),
    (["--mismatch", "-1"], "--mismatch"),
    (["--mismatch", "-3"], "--mismatch"),
    (["--mismatch", "nan"], "--mismatch"),
    (["--seed", "-1"], "--seed"),
    (["--chunk", "0"], "--chunk"),
    (["--workers", "0"], "--workers"),
    (["--conditions", "ideal,windy"], "--conditions"),
    (["--set", "k1=-1"], "k1"),
    (["--law", "paper,nope"], "law"),
    (["--scheduler", "tcp://127.0.0.1:1"], "--workers"),     # _argv passes --workers 1
]


@pytest.mark.parametrize("extra,flag", BAD, ids=[" ".join(b[0]) for b in BAD])
def test_bad_input_exit_2_nothing_written(tmp_path, capsys, extra, flag):
    out = tmp_path / "out"
    argv = _argv(out)
    if extra[0] == "--samples":
        argv = _argv(out, samples=extra[1])
        extra = []
    assert cli.main(argv + extra) == 2
    err = capsys.readouterr().err
    assert f"error: {flag}:" in err
    assert not out.exists()


def test_unreachable_scheduler_within_10_s(tmp_path, capsys):
    out = tmp_path / "out"
    t0 = time.monotonic()
    assert cli.main(_argv(out, "--scheduler", f"tcp://127.0.0.1:{_free_port()}", workers=())) == 2
    assert time.monotonic() - t0 < engine.CONNECT_TIMEOUT + 5
    err = capsys.readouterr().err
    assert "error: --scheduler:" in err and "tcp://HOST:PORT" in err
    assert not out.exists()


def test_out_holding_another_campaign(tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(_argv(out)) == 0
    files = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert len(store.finished(out)) == 6
    capsys.readouterr()
    # a different campaign (another seed), with or without --resume: refused, nothing touched
    for extra in (["--seed", "2"], ["--seed", "2", "--resume"], ["--set", "t_final=3", "--resume"]):
        assert cli.main(_argv(out, *extra)) == 2
        err = capsys.readouterr().err
        assert "error: --out:" in err and "different campaign" in err
    # the same campaign without --resume: refused
    assert cli.main(_argv(out)) == 2
    assert "pass --resume" in capsys.readouterr().err
    # a folder holding something else
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert cli.main(_argv(other)) == 2
    assert "holds no campaign" in capsys.readouterr().err
    assert [p.name for p in other.iterdir()] == ["notes.txt"]
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == files
    # the same campaign with --resume: nothing left to run, the chunks untouched
    mtimes = {p: p.stat().st_mtime_ns for p in (out / store.CHUNKS).iterdir()}
    assert cli.main(_argv(out, "--resume")) == 0
    assert {p: p.stat().st_mtime_ns for p in (out / store.CHUNKS).iterdir()} == mtimes
    rec = json.loads((out / store.RECORD).read_text())
    assert rec["seed"] == 1 and set(config.VERSIONED) <= set(rec["versions"]) and "python" in rec["versions"]
    assert rec["spec_hash"] == config.from_record(rec).spec_hash


def test_manifest_ignores_torn_lines_and_missing_files(tmp_path):
    cfg, out = _campaign(tmp_path, "c", 1, samples=8, chunk_size=4, laws="cartesian")
    names = sorted(store.finished(out))
    assert len(names) == 2
    with open(out / store.MANIFEST, "a") as fh:
        fh.write('{"chunk": "cartesian__ideal__0000')        # a kill mid-append
    store.chunk_path(out, names[0]).unlink()                  # a line whose file is gone runs again
    assert sorted(store.finished(out)) == names[1:]
