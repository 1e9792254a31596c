"""The Python API: one run as an object, validated exactly as the command line validates it.

    import auvpolar
    res = auvpolar.simulate(law="paper")              # Section 4 of the paper, the c backend
                                                      # (CVODES without a compiler)
    res.summary.arrival_time, res.summary.limits["e"].met
    df = res.to_pandas()                              # the 15 CSV columns, t as the index; units in df.attrs
    figs = res.plot()                                 # the paper's Figures 3-7 of this run (stem -> Figure)

A run is `scenario.load`/`scenario.check` then `simulation.run`, `simulation.derived` and
`summary.summarize`: the same calls `auvpolar simulate` makes, so a bad value raises the same
ScenarioError (a ValueError naming the key and the allowed range) that makes the CLI exit 2.
"""
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import extras, paths, registry, scenario
from . import simulation as _sim
from . import summary as _summary
from .result import RunStatus

__all__ = ["Result", "simulate", "column_units", "ScenarioError"]

ScenarioError = scenario.ScenarioError


def column_units(reg: registry.Registry | None = None, law: str | None = None) -> dict[str, str]:
    """Column name -> unit of the samples CSV (simulation.columns), from the registry; with `law`,
    its controller states' columns too (the CSV of that law's run; `trajectory*.units.json`).

    V and V_dot are the law's Lyapunov function and its derivative: their unit depends on the law
    ("mixed" here, "mixed/s").

    Examples
    --------
    >>> column_units()["t"], column_units()["e"]
    ('s', 'm')
    """
    reg = reg or registry.load()
    polar = {c["name"]: c.get("unit", "") for chart in reg.charts.values() if chart.get("singular")
             for c in chart.get("coordinates", ())}
    named = {"t": "s", **{d.name: d.unit for d in reg.states},
             **{name: polar.get(name, "rad" if name != "e" else "m") for name in _sim.POLAR},
             **{d.name: d.unit for d in reg.forces}, "V": "mixed", "V_dot": "mixed/s",
             **({d.name: d.unit for d in reg.law(law).controller_states} if law is not None else {})}
    return {c: named[c] for c in _sim.columns(reg, law)}


@dataclass(frozen=True)
class Result:
    """One run: its validated scenario, the samples, the derived columns and the Summary.

    Attributes
    ----------
    scenario : scenario.Scenario
        The validated scenario of the run (its law is `law`).
    law, backend : str
        The law (an id of the registry) and the backend ("casadi" or "c").
    run : result.RunResult
        The integrator's output: ``run.t`` (n,) in s, ``run.s`` (n, n_s) the states, ``run.status``.
    columns : dict
        The 15 CSV columns at every sample (name -> ndarray), as ``trajectory.csv`` holds them.
    units : dict
        Column name -> unit.
    summary : summary.Summary
        The figures of the run; ``summary.to_dict()`` is ``summary.json``.
    generated : pathlib.Path
        The generated folder the run read.
    """
    scenario: scenario.Scenario
    law: str
    backend: str
    run: _sim.RunResult = field(repr=False)
    columns: dict[str, np.ndarray] = field(repr=False)
    units: dict[str, str] = field(repr=False)
    summary: _summary.Summary = field(repr=False)
    generated: Path = field(repr=False)

    @property
    def t(self) -> np.ndarray:
        """Sample times, s."""
        return self.run.t

    @property
    def s(self) -> np.ndarray:
        """States at the samples, (n, n_s), in the model's order."""
        return self.run.s

    @property
    def status(self) -> RunStatus:
        return self.run.status

    def __repr__(self) -> str:
        return (f"Result(law={self.law!r}, backend={self.backend!r}, status={self.status!r}, "
                f"n_samples={len(self.t)}, t_end={self.summary.t_end:.6g})")

    def to_pandas(self) -> Any:   # a pandas.DataFrame (pandas is an extra)
        """The samples as a pandas DataFrame: time ``t`` (s) as the index, the other 14 CSV columns
        in the CSV's order; ``df.reset_index()`` has the CSV's 15 columns. Units (all 15) are in
        ``df.attrs["units"]``. Needs the `pandas` extra.

        Examples
        --------
        >>> df = auvpolar.simulate(law="paper", t_final=1.0).to_pandas()   # doctest: +SKIP
        >>> df["e"].iloc[-1], df.attrs["units"]["e"]                          # doctest: +SKIP
        """
        pd = extras.need("pandas", "pandas")
        cols = dict(self.columns)
        index = pd.Index(cols.pop("t"), name="t")
        df = pd.DataFrame(cols, index=index)
        df.attrs["units"] = dict(self.units)
        df.attrs.update(law=self.law, backend=self.backend, status=self.status)
        return df

    def to_xarray(self) -> Any:   # an xarray.Dataset (xarray is an extra)
        """The samples as an xarray Dataset over the dimension ``t`` (s), a ``units`` attribute on
        every variable. Needs the `pandas` extra (it installs xarray).

        Examples
        --------
        >>> ds = auvpolar.simulate(law="paper", t_final=1.0).to_xarray()   # doctest: +SKIP
        >>> ds["e"].attrs["units"]                                           # doctest: +SKIP
        'm'
        """
        xr = extras.need("xarray", "pandas")
        t = self.columns["t"]
        ds = xr.Dataset({c: ("t", v, {"units": self.units[c]}) for c, v in self.columns.items() if c != "t"},
                        coords={"t": ("t", t, {"units": self.units["t"]})},
                        attrs={"law": self.law, "backend": self.backend, "status": self.status})
        return ds

    def plot(self, out: str | os.PathLike[str] | None = None, formats: str | tuple[str, ...] = "png",
             style: str = "screen", panels: bool = False) -> dict[str, Any]:   # matplotlib Figures
        """The paper's Figures 3-7 for this run (figures.py, docs/figures.md): {stem: matplotlib Figure},
        the scenario's thrust limits drawn. With `out` (a folder), each is also written there in every
        format of `formats` ("png", "svg", "pdf" or a comma list); `style` "screen" or "paper"; `panels`
        a column of axes per law. Needs the `plot` extra.

        Examples
        --------
        >>> figs = auvpolar.simulate(law="paper", t_final=1.0).plot()      # doctest: +SKIP
        >>> list(figs)[0]                                                    # doctest: +SKIP
        'fig3_e'
        """
        extras.need("matplotlib", "plot")
        from . import figures
        fmts = figures.parse_formats(formats)
        with paths.using(self.generated):
            figs = figures.make_figures([(self.law, self.columns)], limits=figures.thrust_limits(self.scenario),
                                        style=style, panels=panels)
        if out is not None:
            out = Path(out)
            out.mkdir(parents=True, exist_ok=True)
            for name, fig in figs.items():
                figures.save(fig, out / name, fmts, style)
        return figs


def _override_text(key: str, value: object) -> str:
    """`key=value` as `--set` takes it: floats by repr (every digit kept), text as given."""
    if isinstance(value, float):
        return f"{key}={value!r}"
    return f"{key}={value}"


def simulate(scenario_or_path: str | os.PathLike[str] | scenario.Scenario | None = None, law: str | None = None,
             backend: str | None = None, generated: str | os.PathLike[str] | None = None, progress: bool = False,
             **overrides: object) -> Result:
    """Integrate one law of a scenario, as ``auvpolar simulate`` does, and return a Result.

    Parameters
    ----------
    scenario_or_path : None, str, os.PathLike or scenario.Scenario
        None for Section 4 of the paper, a TOML scenario file, or a Scenario already built.
    law : str, optional
        One law of the registry (default: the scenario's first). A list is refused: one call, one law.
    backend : {"c", "casadi"}, optional
        The generated C library (its integrator the key ``method``, default auto), or CVODES on the
        generated CasADi closed loop (default: the scenario's; c when a C compiler is found, else casadi).
    generated : str or os.PathLike, optional
        The derived folder to read (``auvpolar derive --out DIR``); default as the CLI's --generated.
    progress : bool
        A progress bar on stderr for long runs.
    **overrides
        Scenario keys as ``--set`` takes them (``k3=2.5``, ``t_final=10``, ``phi0="-pi/4"``;
        ``auvpolar keys`` lists them).

    Returns
    -------
    Result

    Raises
    ------
    ScenarioError
        A ValueError naming the key and the allowed range, before any work (the CLI's exit 2).

    Examples
    --------
    >>> import auvpolar
    >>> res = auvpolar.simulate(law="paper", t_final=2.0)
    >>> res.status, round(res.summary.t_end, 6)
    ('horizon', 2.0)
    """
    if law is not None and not isinstance(law, str):     # one run, one law: a list would be a second API
        raise ScenarioError("law", f"must be one law's name (a str, e.g. {registry.load(generated).law_ids[0]!r}), got "
                            f"{type(law).__name__} {law!r}: call simulate once per law")
    # as the command line: its options are settings, every other key a `--set key=value`
    settings = {k: overrides.pop(k) for k in scenario.OPTION_KEYS if k in overrides}
    texts = [_override_text(k, v) for k, v in overrides.items()]
    gen = paths.generated_dir(generated)   # the folder of this call, checked; its choice lives only in this
    with paths.using(gen):                 # call and this thread (paths: a context variable), never another's
        registry.load(gen)               # a missing or unreadable spec.json fails here, before any work
        if isinstance(scenario_or_path, scenario.Scenario):
            base = scenario.check(scenario_or_path)
            values = {**scenario.apply_overrides(base.values(), texts),
                      **{k: v for k, v in {**settings, "law": law, "backend": backend}.items() if v is not None}}
            scn = scenario.validate(values, source=base.source, overrides=(*base.overrides, *texts))
        else:
            path = None if scenario_or_path is None else Path(scenario_or_path)
            scn = scenario.load(path, overrides=texts, law=law, backend=backend, **settings)
        if len(scn.laws) != 1:
            raise ScenarioError("law", f"simulate runs one law, got {','.join(scn.laws)}: call it once per law")
        res = _sim.run(scn, scn.laws[0], scn.backend, progress=progress)
        cols = _sim.derived(res, scn)
        summ = _summary.summarize(res, cols, scn)
        return Result(scenario=scn, law=res.law, backend=res.backend, run=res, columns=cols,
                      units=column_units(law=res.law), summary=summ, generated=gen)

