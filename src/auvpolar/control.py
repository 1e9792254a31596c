"""python-control systems of a spec's laws, over the generated CasADi functions (the `control` extra).

    from auvpolar import control as ac
    import control as ct
    loop = ac.closed_loop("cartesian")                     # Section 4's parameters and gains
    resp = ct.input_output_response(loop, T, inputs=0.0, initial_state=ac.initial_state())
    ct.linearize(loop, xeq=0, ueq=0)                        # the law's linearization at the target

Three NonlinearIOSystems, every signal and parameter named as the registry (generated/spec.json)
names it, so the same three calls serve every law of any spec, a user's own included:

- `controller(law)`: inputs the model's state then the law's inputs (psi_d for the Cartesian law);
  outputs the forces. Underneath: the law's generated `tau` function, fed the state, or the chart's
  coordinates of it (the generated `to_polar`) where the law's kernel takes xi = (e, phi, u, v, r).
  Static for a law without controller states; a law with some (an integrator, an estimate: spec.json's
  "controller_states") is a dynamic system whose states are they, by their registry names, its
  update the generated `xc_dot_<law>(s, xc, p, k, inputs)` and its output `tau_<law>(s or xi, xc, ...)`.
- `plant(scenario)`: the model's states, inputs the forces, outputs the states; underneath the
  generated `plant(s, tau, p)`, Eq. (1) and Eq. (2).
- `closed_loop(law)`: the two joined by `control.interconnect` on their signal names; inputs the
  law's inputs, outputs the states; its states are the plant's then the controller's, x = (s, x_c)
  (python-control names them plant_x, ..., controller_<x_c name>), and `initial_state(law=...)`
  gives (s0, x_c0).

Parameters (python-control `params`): the model's parameters and the law's gains by name (m_u,
..., k1, ...), their defaults the scenario's. A parameter the controller cannot read (spec.json's
"known": false, an unknown current) is the plant's alone: the controller takes no such parameter and
its CasADi calls get NaN there (the derivation proves tau and x_c_dot do not read it). Units:
`units(law)` (signal or parameter -> unit).
Every value is checked by the scenario's own rules (scenario.validate), when a system is built and
each time python-control hands it parameters (input_output_response(..., params=), linearize,
interconnect's params, an edited `sys.params`): a bad one raises ScenarioError, a ValueError naming
the parameter and its allowed range (`m_u: must be a finite parameter > 0 (kg), got 0.0`).
Singular laws divide by e: never evaluate them at the target (e = 0). Below the manifest's E_MIN
(1e-12 m for specs/yang.py) the controller switches to zero forces and never calls the kernel
(python-control evaluates every block at zero inputs while it resolves an interconnection); a
response is meaningful only while e stays above the scenario's e_stop: end it before.
"""
import math

import casadi
import numpy as np

from . import extras, paths, registry
from . import generated as _gen
from . import scenario as _scenario

__all__ = ["controller", "plant", "closed_loop", "units", "initial_state", "scenario_params"]


def _ct():
    return extras.need("control", "control")


def _plain(value):
    """A numpy scalar as the Python number the scenario's parser reads; anything else as it is."""
    return value.item() if isinstance(value, np.generic) else value


def _checker(scn, names):
    """check(params): the values of `names` in `params` validated with the rest of `scn` by
    scenario.validate (the same ranges and cross-key rules as a scenario file), in the folder of
    the registry the system was built from; raises ScenarioError naming the first bad one."""
    folder = registry.load().folder
    base = scn.values()
    last = []                                   # the values last found good: python-control asks often

    def check(params):
        given = {n: _plain(params[n]) for n in names if n in params}
        if given == (last[0] if last else None):
            return
        with paths.using(folder):
            _scenario.validate({**base, **given}, source=scn.source)
        last[:] = [given]

    return check


def _system(ct, check, updfcn, outfcn, params, **kwargs):
    """A NonlinearIOSystem whose parameters pass `check` when built and whenever python-control
    updates them before evaluating it (its _update_params, the one door every simulation,
    linearization and interconnection goes through)."""
    class Checked(ct.NonlinearIOSystem):
        def _update_params(self, new_params):
            super()._update_params(new_params)
            check(self._current_params)

    check(params)
    return Checked(updfcn, outfcn, params=params, **kwargs)


def _scn(scenario, law=None):
    """A validated Scenario: None is Section 4, a path is read, a Scenario is checked; with `law` set."""
    if scenario is None:
        scn = _scenario.section4(law=law)
    elif isinstance(scenario, _scenario.Scenario):
        scn = _scenario.check(scenario.with_law(law) if law else scenario)
    else:
        scn = _scenario.load(scenario, law=law)
    return scn


def scenario_params(law=None, scenario=None, generated=None):
    """The python-control parameter defaults of a scenario: model parameters and (with `law`) its gains.

    Examples
    --------
    >>> scenario_params("paper")["m_u"]         # Section 4's surge mass, kg
    1.1274
    """
    with paths.using(generated):
        scn = _scn(scenario, law)
        out = dict(scn.params)
        if law is not None:
            out.update({name: scn.gains[name] for name in scn.law.gain_names})
        return out


def initial_state(scenario=None, generated=None, law=None):
    """The scenario's initial state s0 in the model's order (default Section 4's), for
    ``control.input_output_response(..., initial_state=...)``; with `law`, the state of
    `closed_loop(law)`: s0 then the law's controller states at their initial values (spec.json's
    defaults), so (s0, x_c0) (s0 alone for a law without controller states).

    Examples
    --------
    >>> float(round(initial_state()[0], 6))     # x0 = -e0 cos(theta0) of Section 4, m
    -50.0
    """
    with paths.using(generated):
        s0 = _scn(scenario).s0
        return np.asarray(registry.load().law(law).x0(s0) if law is not None else s0, dtype=float)


def units(law=None, generated=None):
    """Signal and parameter name -> unit, from the registry (states, forces, parameters; with
    `law`, its gains, inputs and controller states).

    Examples
    --------
    >>> units("cartesian")["psi_d"], units()["tau_r"]
    ('rad', 'N m')
    """
    with paths.using(generated):
        reg = registry.load()
        decls = [*reg.states, *reg.forces, *reg.params]
        if law is not None:
            spec = reg.law(law)
            decls += [*spec.gains, *spec.inputs, *spec.controller_states]
        return {d.name: d.unit for d in decls}


def _tau_of_state(reg, law):
    """One CasADi Function (s, p, k, *inputs) -> tau composed from the generated ones: the law's tau,
    fed the chart's coordinates of s where its kernel takes xi; (s, xc, p, k, *inputs) for a law with
    controller states (the generated tau's own arguments after its first)."""
    tau = _gen.load(law.functions["tau"])
    s = casadi.SX.sym("s", len(reg.states))
    args = [casadi.SX.sym(tau.name_in(i), tau.size1_in(i)) for i in range(1, tau.n_in())]
    if law.xi is None:
        first = s
    else:
        named = {d.name: s[i] for i, d in enumerate(reg.states)}
        if reg.polar_function:
            polar = _gen.load(reg.polar_function)(s)
            named.update(zip(("e", "theta", "phi"), polar, strict=True))
        missing = [n for n in law.xi if n not in named]
        if missing:
            raise ValueError(f"law {law.id}: its kernel takes {', '.join(missing)}, which are neither states "
                             f"nor coordinates of the polar chart")
        first = casadi.vertcat(*(named[n] for n in law.xi))
    return casadi.Function(f"tau_of_state_{law.id}", [s, *args], [tau(first, *args)])


def _e_min(reg):
    return float(reg.c.get("constants", {}).get("E_MIN", 0.0))


def _vector(params, names):
    return [float(params[n]) for n in names]


def controller(law, scenario=None, generated=None, name=None, params=None):
    """The law as a python-control NonlinearIOSystem: state (and the law's inputs) in, forces out;
    static, or with the law's controller states as its states.

    Parameters
    ----------
    law : str
        A law of the registry (``auvpolar keys`` lists them).
    scenario : None, str, os.PathLike or scenario.Scenario
        Where the parameter defaults come from (default: Section 4).
    generated : str or os.PathLike, optional
        The derived folder (``auvpolar derive --out DIR``).
    name : str, optional
        The system's name (default ``"controller"``).
    params : dict, optional
        Parameter and gain values replacing the scenario's (checked as the scenario's are).

    Returns
    -------
    control.NonlinearIOSystem
        inputs: the state (paper's spec: x, y in m, psi in rad, u, v in m/s, r in rad/s) then the
        law's inputs (psi_d in rad for the Cartesian law); outputs: the forces (tau_u, tau_v in N,
        tau_r in N m); params: the model's parameters (m_u, m_v kg; m_r kg m^2; d_u, d_v kg/s;
        d_r kg m^2/s) and the law's gains (k1, k2 1/s; k3, k4 kg/s; k5 kg m^2/s), not the unknown
        parameters; states: none, or the law's controller states (their rates `xc_dot_<law>`).
        `units(law)` has them for any spec. A singular law gives zero forces (and still controller
        states) for a state with e < E_MIN (undefined there).

    Examples
    --------
    >>> ctrl = controller("cartesian")
    >>> ctrl.input_labels[-1], ctrl.output_labels
    ('psi_d', ['tau_u', 'tau_v', 'tau_r'])
    """
    ct = _ct()
    with paths.using(generated):
        scn = _scn(scenario, law)                   # validates law and scenario: ScenarioError as at the CLI
        reg = registry.load()
        unknown = set(reg.unknown_param_names)
        # the parameters the controller cannot read are not its own: the plant's alone
        defaults = {n: v for n, v in scenario_params(law, scn).items() if n not in unknown}
        spec = reg.law(law)
        fn = _tau_of_state(reg, spec)
        xc_dot = _gen.load(spec.functions["xc_dot"]) if spec.controller_states else None
        check = _checker(scn, list(defaults))
        defaults.update({n: v for n, v in (params or {}).items() if n not in unknown})
    n_s, n_tau, n_xc = len(reg.states), len(reg.forces), len(spec.controller_states)
    pnames, knames = reg.param_names, spec.gain_names
    e_min = _e_min(reg) if spec.singular else None

    def p_vector(params):
        # NaN at an unknown: the derivation proves the law does not read it, and a NaN would show if it did
        return [math.nan if n in unknown else float(params[n]) for n in pnames]

    def parts(x, u, params):
        u = np.asarray(u, dtype=float)
        s = u[:n_s]
        below = e_min is not None and not math.hypot(s[0], s[1]) >= e_min
        with_xc = [np.asarray(x, dtype=float)] if n_xc else []
        args = [*with_xc, p_vector(params), _vector(params, knames), *([v] for v in u[n_s:])]
        return s, below, args

    def output(t, x, u, params):
        s, below, args = parts(x, u, params)
        if below:
            # the law is undefined there (it divides by e): switch to no force, never divide by zero.
            # python-control asks for it: interconnect first evaluates every block at zero inputs,
            # and a NaN would poison its fixed-point pass over the loop.
            return np.zeros(n_tau)
        return np.array(fn(s, *args)).ravel()

    def update(t, x, u, params):
        s, below, args = parts(x, u, params)
        if below:           # as the forces: the rates are not evaluated where the law is undefined
            return np.zeros(n_xc)
        return np.array(xc_dot(s, *args)).ravel()

    states = {"states": list(spec.xc_names)} if n_xc else {}
    return _system(ct, check, update if n_xc else None, output, defaults,
                   inputs=[*reg.state_names, *spec.input_names], outputs=[d.name for d in reg.forces],
                   name=name or "controller", **states)


def plant(scenario=None, generated=None, name=None, params=None):
    """The model, Eq. (1) and Eq. (2), as a python-control NonlinearIOSystem: forces in, state out.

    Parameters
    ----------
    scenario : None, str, os.PathLike or scenario.Scenario
        Where the parameter defaults come from (default: Section 4).
    generated : str or os.PathLike, optional
        The derived folder.
    name : str, optional
        The system's name (default ``"plant"``).
    params : dict, optional
        Parameter values replacing the scenario's (checked as the scenario's are).

    Returns
    -------
    control.NonlinearIOSystem
        states and outputs: the model's state (paper's spec: x, y m; psi rad; u, v m/s; r rad/s);
        inputs: the forces (tau_u, tau_v N; tau_r N m); params: the model's parameters.

    Examples
    --------
    >>> plant().state_labels
    ['x', 'y', 'psi', 'u', 'v', 'r']
    """
    ct = _ct()
    with paths.using(generated):
        reg = registry.load()
        fn = _gen.load("plant")
        scn = _scn(scenario)
        defaults = scenario_params(None, scn)
        check = _checker(scn, list(defaults))
        defaults.update(params or {})
    pnames = reg.param_names

    def update(t, x, u, params):
        return np.array(fn(x, u, _vector(params, pnames))).ravel()

    def output(t, x, u, params):
        return np.asarray(x, dtype=float)

    names = list(reg.state_names)
    return _system(ct, check, update, output, defaults, inputs=[d.name for d in reg.forces], outputs=names,
                   states=names, name=name or "plant")


def closed_loop(law, scenario=None, generated=None, name=None, params=None):
    """`plant` and `controller(law)` joined by ``control.interconnect`` on their signal names.

    Parameters
    ----------
    law : str
        A law of the registry.
    scenario : None, str, os.PathLike or scenario.Scenario
        Where the parameter and gain defaults come from (default: Section 4).
    generated : str or os.PathLike, optional
        The derived folder.
    name : str, optional
        The system's name (default ``"closed_loop_<law>"``).
    params : dict, optional
        Parameter and gain values replacing the scenario's (checked as the scenario's are).

    Returns
    -------
    control.InterconnectedSystem
        states: the plant's (``plant_x``, ... in python-control's naming), then the law's controller
        states (``controller_xi_x``, ...; `initial_state(law=law)` is their start); inputs: the law's inputs
        (none for the polar laws, psi_d in rad for the Cartesian one); outputs: the state.

    Examples
    --------
    >>> import control as ct
    >>> loop = closed_loop("cartesian")
    >>> ct.linearize(loop, xeq=0, ueq=0).nstates
    6
    """
    ct = _ct()
    with paths.using(generated):
        reg = registry.load()
        params = params or {}
        parts = [plant(scenario, name="plant", params={n: v for n, v in params.items() if n in reg.param_names}),
                 controller(law, scenario, name="controller", params=params)]
        spec = reg.law(law)
    return ct.interconnect(parts, inplist=list(spec.input_names), outlist=list(reg.state_names),
                           inputs=list(spec.input_names), outputs=list(reg.state_names),
                           name=name or f"closed_loop_{law}")
