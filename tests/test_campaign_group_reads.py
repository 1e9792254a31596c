"""The readers a campaign's reports share, which hold one (law, condition) group at a time and a
bounded number of rows per page (so a report's memory does not grow with the number of groups, and
report.html's size does not grow with N): store.columns_by_group against pandas over the same
Parquet files; the success map's listing rule (html/campaign.listed_rows) against a loop written
here; the arrival bars of report.html against pandas' own binning."""
import types

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest

from auvpolar.campaign import layout, store

STATUSES = np.array(["ok", "runaway", "stiff"], dtype=object)


def _write(out, law, condition, lo, hi, rng):
    n = hi - lo
    table = pa.table({"law": [law] * n, "condition": [condition] * n, "index": np.arange(lo, hi, dtype=np.int64),
                      "t_arrival": rng.uniform(0, 30, n), "arrived": rng.random(n) < 0.7,
                      "status": list(STATUSES[rng.integers(0, 3, n)])})
    store.write_chunk(out, layout.chunk_name(law, condition, lo, hi), table)


@pytest.fixture()
def folder(tmp_path):
    rng = np.random.default_rng(7)
    (tmp_path / layout.CHUNKS).mkdir()
    # a law whose name holds the separator: the group is still read from the name alone
    for law in ("paper", "a__law"):
        for condition in ("ideal", "all"):
            for lo in range(0, 10, 4):
                _write(tmp_path, law, condition, lo, min(lo + 4, 10), rng)
    return tmp_path


def test_each_group_holds_exactly_its_rows_as_pandas_reads_them(folder):
    frame = pd.concat([pd.read_parquet(p) for p in sorted((folder / layout.CHUNKS).glob("*.parquet"))])
    cols = store.columns_by_group(folder, ["index", "t_arrival", "arrived", "status"])
    assert sorted(cols) == sorted(frame.groupby(["law", "condition"]).groups)
    for (law, condition), c in cols.items():
        want = frame[(frame["law"] == law) & (frame["condition"] == condition)].sort_values("index")
        order = np.argsort(c["index"])
        assert c["index"][order].tolist() == want["index"].tolist() == list(range(10))
        assert np.array_equal(c["t_arrival"][order], want["t_arrival"].to_numpy())
        assert c["arrived"].dtype == bool and np.array_equal(c["arrived"][order], want["arrived"].to_numpy())
        assert c["status"].dtype == object and c["status"][order].tolist() == want["status"].tolist()
    assert ("paper", "none") not in cols and cols.get(("paper", "none")) is None


def test_a_cell_lists_its_lowest_indices_up_to_the_cap(monkeypatch):
    from auvpolar.html import campaign as page
    monkeypatch.setattr(page, "LIST_MAX", 3)
    rng = np.random.default_rng(1)
    index = rng.permutation(200).astype(np.int64)
    cell = rng.integers(-1, 6, 200)          # -1: outside the map
    got = page.listed_rows(cell, index)
    want = []
    for k in set(cell.tolist()) - {-1}:
        want += sorted(int(i) for i, c in zip(index, cell, strict=True) if c == k)[:3]
    assert index[got].tolist() == sorted(want)
    assert len(got) == 3 * len(set(cell.tolist()) - {-1})


@pytest.mark.parametrize("in_order", [True, False])
def test_a_listing_merged_chunk_by_chunk_is_the_listing_of_all_rows(monkeypatch, in_order):
    """merge_listed over chunks (in index order: its append path; shuffled: its full merge) against
    listed_rows over every row at once, and both against the rule written here as a loop."""
    from auvpolar.html import campaign as page
    monkeypatch.setattr(page, "LIST_MAX", 4)
    rng = np.random.default_rng(3)
    index = np.arange(600, dtype=np.int64)
    cell = rng.integers(-1, 9, 600)
    cell[:50] = 2                            # one cell full from the first chunk on
    starts = list(range(0, 600, 70))
    if not in_order:
        rng.shuffle(starts)
    listing = {}
    for lo in starts:
        part = slice(lo, lo + 70)
        listing = page.merge_listed(listing, {"cell": cell[part], "index": index[part], "x": index[part] * 0.5})
    whole = page.listed_rows(cell, index)
    assert listing["index"].tolist() == index[whole].tolist()
    assert listing["cell"].tolist() == cell[whole].tolist() and np.array_equal(listing["x"], index[whole] * 0.5)
    want = sorted(i for k in set(cell.tolist()) - {-1} for i in index[cell == k][:4].tolist())
    assert listing["index"].tolist() == want


def test_the_arrival_bars_count_the_arrived_runs_per_bin(folder):
    from auvpolar.html import campaign as page
    cfg = types.SimpleNamespace(laws=("paper", "a__law"), conditions=("ideal", "all"),
                                scn=lambda: types.SimpleNamespace(t_final=30.0))
    fig = page.arrival_figure(cfg, folder)
    frame = pd.concat([pd.read_parquet(p) for p in sorted((folder / layout.CHUNKS).glob("*.parquet"))])
    assert len(fig["data"]) == 4
    for trace in fig["data"]:
        law = cfg.laws[0] if trace["xaxis"] == "x" else cfg.laws[1]
        rows = frame[(frame["law"] == law) & (frame["condition"] == trace["name"]) & frame["arrived"]]
        edges = np.linspace(0, 30, page.ARRIVAL_BINS + 1)
        binned = pd.cut(rows["t_arrival"], edges, right=False, include_lowest=True).value_counts(sort=False)
        assert trace["y"] == binned.tolist() and sum(trace["y"]) == len(rows)
        assert trace["x"] == pytest.approx(((edges[:-1] + edges[1:]) / 2).tolist())
