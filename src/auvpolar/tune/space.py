"""What a tune searches: the law's gains, each log-uniform in [LO, HI], and the conditions a point
must meet before any trajectory runs.

    ranges = space.ranges(law, scn, ["k1=0.05:2"], names=None)      # every gain, a decade either side
    space.violated(law, scn.params, gains)                           # [] or the conditions broken

A gain's range lies within its declared constraint (every gain of a spec is > 0, so a log range).
The law's conditions the registry states as rates (Theorem 2's cascade: "z_u: k3/(m + m_au)" must
exceed "e: k1") are arithmetic of the gains and the parameters, evaluated here without SymPy: a
point that breaks one is refused, so a tuned law keeps the hypotheses its proof rests on.
"""
import math
from dataclasses import dataclass

from .. import constraints


class TuneError(ValueError):
    """A bad tune argument: `flag` names it, the message gives the allowed form."""

    def __init__(self, flag, message):
        super().__init__(f"{flag}: {message}")
        self.flag = flag


DECADE = 10.0        # the default range: the scenario's value / DECADE to its value * DECADE


@dataclass(frozen=True)
class GainRange:
    name: str
    lo: float
    hi: float

    def text(self):
        return f"{self.name}={self.lo!r}:{self.hi!r}"


def ranges(law, scn, texts=(), names=None):
    """The GainRange of each tuned gain, in the law's order: `names` (default: all of the law's gains),
    each at a decade either side of the scenario's value unless `texts` ("NAME=LO:HI") give it."""
    gains = list(law.gain_names)
    chosen = list(gains if not names else names)
    unknown = [n for n in chosen if n not in gains]
    if unknown:
        raise TuneError("--gains", f"{', '.join(unknown)} not a gain of the {law.id} law (its gains: "
                        f"{', '.join(gains)})")
    given = {}
    for text in texts:
        name, sep, spec = str(text).partition("=")
        lo_hi = spec.split(":")
        if not sep or len(lo_hi) != 2:
            raise TuneError("--range", f"expected NAME=LO:HI (0 < LO < HI), got {text!r}")
        name = name.strip()
        if name not in chosen:
            raise TuneError("--range", f"{name!r} is not a tuned gain (tuned: {', '.join(chosen)})")
        try:
            lo, hi = (float(x) for x in lo_hi)
        except ValueError:
            raise TuneError("--range", f"LO and HI must be numbers, got {text!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise TuneError("--range", f"{name}: needs finite 0 < LO < HI (a gain is > 0, searched on a log "
                            f"scale), got {text!r}")
        given[name] = (lo, hi)
    out = []
    for name in gains:
        if name not in chosen:
            continue
        value = scn.gains[name]
        lo, hi = given.get(name, (value / DECADE, value * DECADE))
        out.append(GainRange(name, lo, hi))
    return tuple(out)


def _value(text, values):
    expr, _ = constraints.parse(f"{text} > 0")
    return constraints._value(expr, values, text)


def violated(law, params, gains):
    """[message] of each of the law's rate conditions that the point (params, gains) breaks: every
    rate of `rates` must be at least the rate of `than` (the registry's conditions, spec.json)."""
    values = {**params, **gains}
    out = []
    for cond in law.conditions:
        if "rates" not in cond or "than" not in cond:
            continue
        than_name, _, than_text = cond["than"].partition(":")
        than = _value(than_text.strip(), values)
        for rate in cond["rates"]:
            name, _, text = rate.partition(":")
            r = _value(text.strip(), values)
            if not r >= than:
                out.append(f"{cond['id']} ({cond.get('source', '')}): {name.strip()} decays at {text.strip()} = "
                           f"{r:.4g}, slower than {than_name.strip()} at {than_text.strip()} = {than:.4g}")
    return out
