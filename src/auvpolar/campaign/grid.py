"""The success map's grid, one rule for success_map.png (figures.py) and report.html (html/campaign.py),
free of matplotlib: the first two drawn start keys (a log axis for a log-uniform key; start_x,
start_y when fewer than two are drawn), bins_per_axis(N) = floor(sqrt(N / PER_BIN)) bins per axis,
between 2 and MAX_BINS, so a bin holds about PER_BIN of a panel's N starts. The cells are counted
chunk by chunk (map_counts): a map holds its counts and one chunk's rows, whatever N."""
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


def bin_of(values, e):
    """Each value's bin in `e` as numpy.histogram counts it (the last bin holds its right edge), -1 outside."""
    i = np.searchsorted(e, values, side="right") - 1
    i[values == e[-1]] = len(e) - 2
    i[(values < e[0]) | (values > e[-1])] = -1
    return i


def map_counts(out, cfg, names, columns=(), on_chunk=None):
    """One group's map (the chunks `names` of folder `out`): (ex, ey, n, kept), n and kept the
    (bins, bins) counts of starts and of those that kept station. on_chunk(c, cell), if given, sees
    each chunk's columns (the map's and `columns`) with each row's cell, ix * bins + iy, or -1."""
    from . import store
    (kx, logx, limx), (ky, logy, limy) = map_axes(cfg)
    bins = bins_per_axis(cfg.samples)
    extent = {kx: [np.inf, -np.inf], ky: [np.inf, -np.inf]}     # [min, max] of each key's values
    if not (limx and limy):                         # the drawn start's own extent: a first pass
        for c in store.group_chunks(out, names, [kx, ky]):
            for k, e in extent.items():
                e[:] = [min(e[0], float(np.min(c[k]))), max(e[1], float(np.max(c[k])))]
    ex = edges(logx, limx, np.array(extent[kx]), bins)
    ey = edges(logy, limy, np.array(extent[ky]), bins)
    n, kept = np.zeros((bins, bins)), np.zeros((bins, bins))
    for c in store.group_chunks(out, names, list(dict.fromkeys([kx, ky, "station_kept", *columns]))):
        ix, iy = bin_of(c[kx], ex), bin_of(c[ky], ey)
        inside = (ix >= 0) & (iy >= 0)
        np.add.at(n, (ix[inside], iy[inside]), 1)
        np.add.at(kept, (ix[inside], iy[inside]), c["station_kept"][inside].astype(float))
        if on_chunk is not None:
            on_chunk(c, np.where(inside, ix * bins + iy, -1))
    return ex, ey, n, kept
