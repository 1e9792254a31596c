"""A point's campaign and its score: the campaign engine on Dask is the tuner's inner loop.

    stats = objective.evaluate(client, setup, gains, out, seed)   # {condition: Stats}
    objective.loss(stats, setup)                                  # lower is better

The score is lexicographic in the order a user ranks laws (issue: success in the worst condition,
then arrival time, then energy), made one number: 1 - the worst condition's success (station kept),
plus ARRIVAL_WEIGHT / samples times the mean over the conditions of the median arrival (a run that
kept no station counts t_final) over t_final, plus a tenth of that weight times the mean of
log10(1 + median energy) / ENERGY_DECADES. One more run that keeps station (1 / samples) outweighs
any change of the other two terms, and arrival outweighs energy.
"""
import math
from dataclasses import dataclass

import numpy as np

ARRIVAL_WEIGHT = 0.1      # times 1 / samples: below one run's share of the success
ENERGY_DECADES = 20.0     # log10(1 + energy) / this is below 1 for any energy under 1e20 N^2 s


@dataclass(frozen=True)
class Setup:
    """What every campaign of a tune shares (plain values: the campaign's config.build arguments)."""
    scenario: str
    overrides: tuple
    law: str
    conditions: str
    samples: int
    vary: tuple
    mismatch: float
    chunk: int
    t_final: float


@dataclass(frozen=True)
class Stats:
    success: float            # station kept
    first_passage: float      # arrived at some time
    median_arrival: float     # over all runs, t_final for a run that kept no station (s)
    median_energy: float      # N^2 s, the whole run


def config_of(setup, gains, seed):
    from ..campaign import config
    sets = [f"{name}={value!r}" for name, value in gains.items()]
    return config.build(setup.scenario, [*setup.overrides, *sets], laws=setup.law, samples=setup.samples,
                        vary=list(setup.vary), mismatch=setup.mismatch, seed=seed, conditions=setup.conditions,
                        chunk=setup.chunk)


def evaluate(client, setup, gains, out, seed, generated):
    """The campaign of `gains` with the draws of `seed` in folder `out` (a finished one is read back,
    not run again), as {condition: Stats}."""
    from ..campaign import engine
    engine.run_in(client, config_of(setup, gains, seed), out, generated)
    return stats_of(out, setup.t_final)


def stats_of(out, t_final):
    from ..campaign import store
    cols = store.columns_by_group(out, ["station_kept", "arrived", "t_arrival", "energy"])
    stats = {}
    for (_, cond), c in cols.items():
        kept = c["station_kept"].astype(bool)
        arrival = np.where(kept, c["t_arrival"], t_final)
        stats[cond] = Stats(float(kept.mean()), float(c["arrived"].astype(bool).mean()), float(np.median(arrival)),
                            float(np.median(c["energy"])))
    return stats


def loss(stats, setup):
    worst = min(s.success for s in stats.values())
    arrival = float(np.mean([s.median_arrival / setup.t_final for s in stats.values()]))
    # a median energy that is not finite (most runs diverged) scores as the largest
    energy = float(np.mean([min(1.0, math.log10(1 + s.median_energy) / ENERGY_DECADES)
                            if math.isfinite(s.median_energy) else 1.0 for s in stats.values()]))
    weight = ARRIVAL_WEIGHT / setup.samples
    return (1 - worst) + weight * arrival + weight / 10 * energy
