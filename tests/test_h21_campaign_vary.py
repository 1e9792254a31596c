"""--vary's two spellings: sweep's KEY=START:STOP:COUNT (evenly spaced) and campaign's KEY=DIST:LO:HI
(random draws); each command refuses the other's with a message showing its own. And the campaign
package's modules import one another without a circle."""
import ast
from pathlib import Path

import pytest

from auvpolar import cli, scenario, sweep
from auvpolar.campaign import config

CAMPAIGN = Path(config.__file__).parent


def test_campaign_refuses_sweeps_form_showing_its_own():
    with pytest.raises(config.CampaignError) as err:
        config.parse_vary("e0=1:3:5", scenario.load(None, law="paper", backend="c"))
    msg = str(err.value)
    assert msg.startswith("--vary") and "sweep" in msg and config.SWEEP_VARY in msg
    assert config.VARY_FORM in msg and "e0=uniform:1:3" in msg


def test_sweep_refuses_campaigns_form_showing_its_own():
    for dist in config.DISTRIBUTIONS:
        with pytest.raises(scenario.ScenarioError) as err:
            sweep.parse_vary(f"k4={dist}:1:3")
        msg = str(err.value)
        assert "campaign" in msg and config.VARY_FORM in msg and config.SWEEP_VARY in msg and "k4=" in msg


def test_each_help_shows_both_spellings(capsys):
    for cmd in ("sweep", "campaign"):
        with pytest.raises(SystemExit):
            cli.main([cmd, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        assert config.SWEEP_VARY in text and config.VARY_FORM in text, cmd


def _imports(path):
    """The sibling modules of the campaign package that `path` imports, anywhere in it (lazy ones too)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            names |= {node.module} if node.module else {a.name for a in node.names}
    return {n.split(".")[0] for n in names}


def test_the_campaign_modules_import_without_a_circle():
    graph = {p.stem: _imports(p) & {q.stem for q in CAMPAIGN.glob("*.py")} for p in CAMPAIGN.glob("*.py")}

    def reach(start):
        seen, todo = set(), [start]
        while todo:
            for nxt in graph[todo.pop()]:
                if nxt not in seen:
                    seen.add(nxt)
                    todo.append(nxt)
        return seen
    circles = sorted(m for m in graph if m in reach(m))
    assert not circles, {m: sorted(graph[m]) for m in circles}
