"""The success map's grid, one rule for success_map.png (figures.py) and report.html (html/campaign.py),
free of matplotlib: the first two drawn start keys (a log axis for a log-uniform key; start_x,
start_y when fewer than two are drawn), bins_per_axis(N) = floor(sqrt(N / PER_BIN)) bins per axis,
between 2 and MAX_BINS, so a bin holds about PER_BIN of a panel's N starts."""
import math

import numpy as np

PER_BIN = 5                # starts per bin of the success map, on average
MAX_BINS = 20


def bins_per_axis(n):
    """Bins per axis of the success map for n starts per panel: about PER_BIN starts per bin."""
    return int(min(MAX_BINS, max(2, math.floor(math.sqrt(n / PER_BIN)))))


def map_axes(cfg):
    """[(key, log, (lo, hi) or None)] of the map's two axes: the first two drawn keys, else start_x, start_y."""
    if len(cfg.vary) >= 2:
        return [(v.key, v.dist == "log", (v.lo, v.hi)) for v in cfg.vary[:2]]
    return [("start_x", False, None), ("start_y", False, None)]


def edges(log, lim, values, bins):
    """bins + 1 edges over the drawn range `lim`, else over the values; log-spaced on a log axis."""
    lo, hi = lim if lim else (float(np.min(values)), float(np.max(values)) + 1e-12)
    return np.geomspace(lo, hi, bins + 1) if log else np.linspace(lo, hi, bins + 1)
