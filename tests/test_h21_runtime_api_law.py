"""auvpolar.simulate(law=...) takes one law's name: a list (or any non-string) is refused, naming law.

Before: simulate(law=['paper']) ran, although the API documents law as a str."""
import pytest

import auvpolar


@pytest.mark.parametrize("law", [["paper"], ("paper",), 3, b"paper"])
def test_a_non_string_law_is_refused(law):
    with pytest.raises(auvpolar.ScenarioError) as err:
        auvpolar.simulate(law=law, t_final=0.1)
    assert err.value.key == "law" and "once per law" in str(err.value)


def test_a_string_law_runs():
    assert auvpolar.simulate(law="paper", t_final=0.1).law == "paper"
