"""auvpolar.load_campaign on a folder of campaigns (make campaign writes out/campaign/section4 and
out/campaign/bluerov2): every sub-campaign's rows, a column naming each; written here with pyarrow."""
import json

import pytest

pa = pytest.importorskip("pyarrow", reason="needs the pandas extra: pip install 'auvpolar[pandas]'")
pq = pytest.importorskip("pyarrow.parquet")
pytest.importorskip("pandas")

import auvpolar  # noqa: E402
from auvpolar.campaign_frame import SUB_CAMPAIGN  # noqa: E402


def _campaign(folder, meta, columns):
    (folder / "chunks").mkdir(parents=True)
    (folder / "campaign.json").write_text(json.dumps(meta))
    pq.write_table(pa.table(columns), folder / "chunks" / "paper__ideal__000000000000-000000000002.parquet")


def test_a_folder_of_campaigns_loads_each_with_a_column_naming_it(tmp_path):
    _campaign(tmp_path / "section4", {"seed": 1}, {"law": ["paper", "paper"], "index": [0, 1],
                                                   "delta_m_u": [0.1, -0.1]})
    _campaign(tmp_path / "bluerov2", {"seed": 2}, {"law": ["paper"], "index": [0], "delta_m": [0.05]})
    (tmp_path / "notes").mkdir()                                      # not a campaign: ignored
    df = auvpolar.load_campaign(tmp_path)
    assert list(df.columns)[0] == SUB_CAMPAIGN
    assert df[SUB_CAMPAIGN].tolist() == ["bluerov2", "section4", "section4"]      # by name
    assert df["index"].tolist() == [0, 0, 1]
    assert df["delta_m"].isna().tolist() == [False, True, True]          # the BlueROV2 has no m_u, and so on
    assert df["delta_m_u"].isna().tolist() == [True, False, False]
    assert df.attrs["campaign"] == {"bluerov2": {"seed": 2}, "section4": {"seed": 1}}
    some = auvpolar.load_campaign(tmp_path, columns=["index", "delta_m_u"])
    assert list(some.columns) == [SUB_CAMPAIGN, "index", "delta_m_u"]
    assert auvpolar.load_campaign(tmp_path / "section4")["index"].tolist() == [0, 1]      # one, as before


def test_a_folder_without_any_campaign_says_so(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="campaign.json"):
        auvpolar.load_campaign(tmp_path)
