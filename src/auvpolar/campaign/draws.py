"""The drawn inputs of trajectory `index`: a function of (seed, index) only.

    d = draws.draw(cfg, np.arange(lo, hi))     # {"e0": ..., "theta0": ..., "delta_m_u": ..., ...}
    s0 = draws.starts(scn, d, cfg.vary)        # (n, n_s) initial states

Each trajectory has its own Philox stream, keyed by the campaign's seed with the trajectory's index
in the high words of the counter (so no two indices share a block however many values one draws):
the same index gives the same values in any chunk, on any worker, in any order.
"""
import math

import numpy as np

from ..scenario import keyset
from ..scenario.record import start_of
from . import config


def uniforms(seed, index, k):
    """(len(index), k) uniforms in [0, 1): row j from the Philox stream of (seed, index[j])."""
    out = np.empty((len(index), k))
    for j, i in enumerate(np.asarray(index, dtype=np.uint64)):
        out[j] = np.random.Generator(np.random.Philox(key=int(seed), counter=int(i) << 128)).random(k)
    return out


def _map(v, u):
    if v.dist == "uniform":
        return v.lo + (v.hi - v.lo) * u
    if v.dist == "log":
        return np.exp(math.log(v.lo) + (math.log(v.hi) - math.log(v.lo)) * u)
    raise ValueError(f"--vary: unknown distribution {v.dist!r} (known: {', '.join(config.DISTRIBUTIONS)})")


def draw(cfg, index):
    """{name: (n,) array} of every drawn input of cfg.drawn, for the trajectories `index`."""
    names = cfg.drawn
    u = uniforms(cfg.seed, index, len(names))
    out = {v.key: _map(v, u[:, j]) for j, v in enumerate(cfg.vary)}
    for j, name in enumerate(names[len(cfg.vary):], start=len(cfg.vary)):
        out[name] = cfg.mismatch * (2.0 * u[:, j] - 1.0)      # uniform in [-|M|, |M|]
    return out


def starts(scn, drawn, vary):
    """The initial states: the scenario's start with the drawn keys replaced (Scenario.s0's convention)."""
    keys = [v.key for v in vary]
    n = len(next(iter(drawn.values()))) if drawn else 0
    ks = keyset.keys()                       # once: Scenario.s0 looks them up for every start
    columns = {k: np.asarray(drawn[k], dtype=float).tolist() for k in keys}
    return np.array([start_of(scn.frame, {**scn.initial, **{k: columns[k][j] for k in keys}}, ks)
                     for j in range(n)], dtype=float).reshape(n, -1)
