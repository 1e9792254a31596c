"""One chunk of a campaign: trajectories [lo, hi) of one law under one condition, through the C batch.

    table = chunk.run(cfg, generated, "paper", "ideal", 0, 250)     # a pyarrow.Table, one row per trajectory

This is the task a Dask worker runs: a pure function of its arguments (the drawn inputs come from
(seed, index), draws.py), so a task lost with its worker is simply run again and gives the same rows.
"""
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from .. import clib, paths, registry, truth
from . import config, draws, layout

# the truth-plant fields each term of a condition (config.CONDITIONS) switches on (spec.json c.truth settings)
TERM_FIELDS = {"saturation": ("tau_max", "tau_rate_max"), "current": ("vc_x", "vc_y", "gm_tau", "gm_sigma"),
               "noise": ("noise_sigma",), "sampled": ("f_c", "delay")}


@dataclass(frozen=True)
class Chunk:
    law: str
    condition: str
    lo: int
    hi: int

    @property
    def name(self):
        return layout.chunk_name(self.law, self.condition, self.lo, self.hi)

    @property
    def size(self):
        return self.hi - self.lo


def plan(cfg):
    """Every chunk of the campaign, in a fixed order (a generator: nothing of size N is held)."""
    return (Chunk(law, cond, lo, min(lo + cfg.chunk, cfg.samples))
            for law in cfg.laws for cond in cfg.conditions for lo in range(0, cfg.samples, cfg.chunk))


def start_columns():
    return tuple(f"start_{d.name}" for d in registry.load().states)


def _settings():
    """The truth plant's scenario settings (spec.json c.truth), p_truth's deltas and the seed aside."""
    return [st for st in truth.block()["settings"] if st["field"] not in ("p_truth", "seed")]


def _given(scn):
    """{key: value} of the truth settings the scenario sets away from their defaults."""
    values = scn.values()
    return {st["key"]: float(values[st["key"]]) for st in _settings()
            if st["key"] in values and float(values[st["key"]]) != float(st["default"])}


def conditions(scn, condition):
    """The truth.Conditions of one campaign condition: the scenario's settings of its terms, the rest ideal."""
    fields = {f for term in config.CONDITIONS[condition] for f in TERM_FIELDS.get(term, ())}
    given = _given(scn)
    return truth.Conditions.from_settings({st["key"]: given[st["key"]] for st in _settings()
                                           if st["field"] in fields and st["key"] in given})


def check_conditions(cfg):
    """Refuse, before any work, a condition whose terms the scenario leaves all ideal (it would only
    repeat `ideal`), naming the scenario keys that set it; one term set is enough (noise without
    sampling, say, with every sigma set to 0)."""
    scn = cfg.scn()
    given = _given(scn)
    values = scn.values()
    fixed = [n for n in config.delta_names() if float(values.get(n, 0)) != 0]
    if fixed:
        raise config.CampaignError("--scenario", f"sets {', '.join(fixed)}: a campaign draws each trajectory's deltas "
                                   f"(--mismatch, under the mismatch and all conditions); remove them from the "
                                   f"scenario")
    for cond in cfg.conditions:
        terms = [t for t in config.CONDITIONS[cond] if t in TERM_FIELDS]      # the mismatch is drawn (--mismatch)
        keys = [st["key"] for st in _settings() if any(st["field"] in TERM_FIELDS[t] for t in terms)]
        if terms and not any(k in given for k in keys):
            tables = ", ".join(f"[{t}]" for t in dict.fromkeys(map(_table, keys)))
            raise config.CampaignError("--conditions", f"{cond} needs {' and '.join(terms)} terms, but the scenario "
                                       f"sets none of {', '.join(keys)} (in {tables})")
        if "mismatch" in config.CONDITIONS[cond] and cfg.mismatch == 0:
            raise config.CampaignError("--conditions", f"{cond} needs a mismatch: --mismatch must be non-zero")


def _table(key):
    return next(st["table"] for st in truth.block()["settings"] if st["key"] == key)


def compute(cfg, scn, law, condition, s0, drawn, index):
    """The truth plant's metrics of these trajectories (truth.run_batch), status as a name."""
    deltas = np.column_stack([drawn[n] for n in config.delta_names()])
    spec = registry.load().law(law)
    out = truth.run_batch(law, x0_of(spec, s0), p_nominal=scn.p, k=[scn.gains[g] for g in spec.gain_names],
                          inputs=[scn.inputs[n] for n in spec.input_names], conditions=conditions(scn, condition),
                          p_truth=truth.p_truth_of(scn.p, deltas), seed=cfg.seed, index=index,
                          hold_radius=scn.hold_radius_value, **truth.integration(scn))
    names = {v: k.removeprefix("ERR_").lower() for k, v in clib.status().items()}
    out["status"] = np.array([names.get(int(c), str(int(c))) for c in out["status"]], dtype=object)
    for flag in ("arrived", "stiff_fired"):
        out[flag] = out[flag].astype(bool)
    out.update(station_keeping(out, scn))
    return out


def station_keeping(metrics, scn):
    """The campaign's success, from the hold's metrics of runs made with hold_radius (columns):
    held_for (s), the final hold's length, from t_settled (the last time the true e fell below
    e_stop, after which it never rose above the hold radius) to the run's end (NaN: no final hold);
    station_kept: arrived, ran to t_final (no early stop) and held_for >= hold_time. A run that flew
    through the target at speed and came back holds from its return. kept_from_first_arrival: the
    hold from the first arrival, never lost, for hold_time (the criterion before the final hold)."""
    arrived = np.asarray(metrics["arrived"], dtype=bool)
    t_left, t_end = np.asarray(metrics["t_left"], dtype=float), np.asarray(metrics["t_end"], dtype=float)
    t_settled = np.asarray(metrics["t_settled"], dtype=float)
    ran = arrived & (t_end == scn.t_final)
    held_for = np.where(arrived & ~np.isnan(t_settled), t_end - t_settled, np.nan)
    kept = ran & ~np.isnan(t_settled) & (held_for >= scn.hold_time)
    first = ran & np.isnan(t_left) & (t_end - np.asarray(metrics["t_arrival"], dtype=float) >= scn.hold_time)
    return {"held_for": held_for, "station_kept": kept, "kept_from_first_arrival": first}


def x0_of(spec, s0):
    """The rows of x0 = (s0, x_c0): each draw's start, then the law's initial controller states (none
    for a law without them)."""
    return spec.x0_rows(s0)


def inputs(cfg, scn, condition, index):
    """(drawn inputs as applied, s0) of trajectories `index`: the deltas are zero unless the condition
    has the mismatch."""
    drawn = draws.draw(cfg, index)
    s0 = draws.starts(scn, drawn, cfg.vary)
    if "mismatch" not in config.CONDITIONS[condition]:
        drawn = {k: (np.zeros_like(v) if k.startswith("delta_") else v) for k, v in drawn.items()}
    # a model's kinematic current: the truth plant takes it from [current], never mismatched (spec.json c.truth)
    fixed = {f"delta_{n}" for n in truth.block().get("current_parameters", ())}
    drawn = {k: (np.zeros_like(v) if k in fixed else v) for k, v in drawn.items()}
    return drawn, s0


def simulate(cfg, scn, law, condition, index):
    """One trajectory of the campaign again, with its samples: truth's single run (samples (t, x_true),
    controls (t, tau applied, measured s), SimResult, metrics) on the row's inputs, seed and index."""
    drawn, s0 = inputs(cfg, scn, condition, np.array([index], dtype=np.uint64))
    spec = registry.load().law(law)
    deltas = [drawn[n][0] for n in config.delta_names()]
    return truth.lib().simulate(law, x0_of(spec, s0)[0], p_nominal=scn.p, k=[scn.gains[g] for g in spec.gain_names],
                                inputs=[scn.inputs[n] for n in spec.input_names],
                                conditions=conditions(scn, condition), p_truth=truth.p_truth_of(scn.p, deltas),
                                seed=cfg.seed, index=int(index), sample_dt=scn.sample_dt,
                                hold_radius=scn.hold_radius_value, **truth.integration(scn))


class DigestMismatch(RuntimeError):
    """The worker's generated folder is not the derivation the campaign was configured with."""


def check_digest(cfg, folder):
    """Refuse to run a chunk on another derivation than the client's (cfg.generated, spec.json's sha256)."""
    found = config.spec_digest(folder)
    if found != cfg.generated:
        import socket
        raise DigestMismatch(f"the generated folder {folder} on worker host {socket.gethostname()} has spec.json "
                             f"digest {found[:16]}, but the campaign was configured with {cfg.generated[:16]}: "
                             f"every worker must read the client's derivation (same path, same contents)")


def run(cfg, generated, law, condition, lo, hi):
    """The rows of trajectories lo..hi-1 of `law` under `condition`, once the worker's generated folder
    is checked to be the campaign's (its spec.json digest)."""
    before = paths._chosen
    paths.use(generated)
    try:
        check_digest(cfg, paths.generated_dir())
        scn = cfg.scn().with_law(law)
        index = np.arange(lo, hi, dtype=np.uint64)
        drawn, s0 = inputs(cfg, scn, condition, index)
        metrics = compute(cfg, scn, law, condition, s0, drawn, index)
        n = hi - lo
        cols = {"law": pa.array([law] * n, pa.string()), "condition": pa.array([condition] * n, pa.string()),
                "index": pa.array(index, pa.uint64()),
                **{k: pa.array(v, pa.float64()) for k, v in drawn.items()},
                **{name: pa.array(s0[:, j], pa.float64()) for j, name in enumerate(start_columns())},
                **{k: pa.array(list(v) if v.dtype == object else v) for k, v in metrics.items()}}
        return pa.table(cols)
    finally:
        paths.use(before)
