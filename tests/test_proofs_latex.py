"""Every claim's LaTeX in the committed proofs.json files states the claim: none is a relation SymPy
evaluated to a boolean (Eq(symbol, Matrix) is False, and was printed as \\text{False} under claims that
hold; report.html renders these as MathML)."""
import json

import pytest
from conftest import ROOT

FOLDERS = [ROOT / "generated", ROOT / "generated" / "bluerov2"]


@pytest.mark.parametrize("folder", FOLDERS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_claim_is_printed_as_a_boolean(folder):
    obs = json.loads((folder / "proofs.json").read_text())["obligations"]
    bad = [o["id"] for o in obs if (o["claim"].get("latex") or "").strip() in (r"\text{False}", r"\text{True}")]
    assert bad == []
    assert all((o["claim"].get("latex") or "x") for o in obs)
