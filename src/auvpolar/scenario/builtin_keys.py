"""The runtime's own scenario keys and their defaults: the run settings, the polar start, the
limits and [certify]. Plain data that imports nothing, so two readers share one source:
auvpolar.scenario builds its keys from it, and derivations/reserved.py loads this file by path
(derivations never import the runtime) to refuse a spec name that would clash with a key."""

# Run settings and their defaults; None means "derived" (law: the spec's first law; atol: see
# Scenario.atol_value; hold_radius: Scenario.hold_radius_value).
RUN_DEFAULTS = {
    # backend None: scenario.default_backend(), c when a C compiler is found, else casadi
    "law": None, "backend": None, "t_final": 30.0, "dt": 1e-3, "e_stop": 1e-3,
    "sample_dt": 0.01, "rtol": 1e-10, "atol": None, "check_every": 10, "check_rtol": 1e-6,
    # the c backend's integrator (spec.json's "c"."methods"); auto measured fastest at equal accuracy
    # (docs/integrators.md); the casadi backend always runs CVODES
    "method": "auto",
    # station keeping, as a campaign judges it: arrive within e_stop, then stay within hold_radius
    # (2 e_stop when not given) for the rest of the run, at least hold_time seconds
    "hold_radius": None, "hold_time": 0.0,
}
# the polar start [initial]; the Cartesian one is initial_key(state) of each state of the model
POLAR_KEYS = ("e0", "phi0", "theta0")
# [certify]: what derivations/pipeline.certify_timeout reads from a spec's defaults TOML (the same
# default and bound; tests/test_certify.py pins the default against derivations' own).
CERTIFY_DEFAULTS = {"timeout": 30.0}
CERTIFY_TIMEOUT_MAX = 3600.0
# The thresholds "-> 0 at the end" is judged by (SI units: m, rad, m/s, rad/s, N and N m).
LIMIT_DEFAULTS = {"limit_e": 1e-2, "limit_phi": 1e-2, "limit_u": 1e-2, "limit_v": 1e-2, "limit_r": 1e-2,
                  "limit_tau": 1e-2}
LIMIT_KEYS = tuple(LIMIT_DEFAULTS)
LIMIT_UNITS = {"limit_e": "m", "limit_phi": "rad", "limit_u": "m/s", "limit_v": "m/s", "limit_r": "rad/s",
               "limit_tau": "N, N m"}


def initial_key(state: str) -> str:
    """The [initial] key of a model state: x -> x0."""
    return f"{state}0"
