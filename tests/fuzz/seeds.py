"""The seed corpus of tests/fuzz/fuzz_auvpolar.c: issue 8's inputs, issue 21's (the independent
fuzzer's findings: the adaptive methods, the batch's max_steps, the truth plant) and ordinary
Section 4 calls.

    python tests/fuzz/seeds.py tests/fuzz/seeds     # (re)write the seed files

Each seed is one call in the harness's input layout (its header comment): a function byte, a
null-mask byte, then the arguments, every real as tag 0 + 8 raw bytes and every int as tag 0 +
4 raw bytes, so the values are exact. test_fuzz_c.py checks the committed files are these.
"""
import math
import struct
import sys
from pathlib import Path

# the harness's FN_* order
FUNCTIONS = ["strerror", "to_polar", "tau_paper", "tau_corrected", "tau_cartesian", "plant", "rk4_step",
             "max_samples", "simulate", "check_run", "doubling_norm", "simulate_batch", "schedule_of", "run",
             "run_size",
             "simulate_adaptive", "simulate_batch_limited", "truth", "truth_noise", "truth_vc"]
# the integrators' enum order (derivations/c/api.py METHODS)
METHODS = {"rk4": 0, "dopri5": 1, "dop853": 2, "rodas4": 3, "auto": 4}
DBL_MAX = 1.7976931348623157e308
LAWS = {"paper": 0, "corrected": 1, "cartesian": 2}
INT_MAX = 2**31 - 1


def section4():
    """Section 4's p, k and s0 (derivations/section4.py, the one source of the printed values)."""
    root = Path(__file__).resolve().parents[2]
    sys.path.insert(0, str(root))
    from derivations import section4 as s4
    p = [float(s4.PARAMS[k]) for k in ("m_u", "m_v", "m_r", "d_u", "d_v", "d_r")]
    k = [float(s4.GAINS[f"k{i}"]) for i in range(1, 6)]
    s0 = [float(v) for v in s4.initial_state()]
    xi0 = [float(s4.E0), float(s4.PHI0), *(float(s4.NU0[c]) for c in "uvr")]
    return p, k, s0, xi0


def real(x):
    return b"\x00" + struct.pack("<d", x)


def reals(xs):
    return b"".join(real(x) for x in xs)


def integer(i):
    return b"\x00" + struct.pack("<i", i)


def call(fn, *fields):
    return bytes([FUNCTIONS.index(fn), 0]) + b"".join(fields)


def options(t_final, dt, e_stop, sample_dt, check_every, check_rtol=1e-6):
    return reals([t_final, dt, e_stop, sample_dt]) + integer(check_every) + real(check_rtol)


def simulate(law, s0, p, k, psi_d, opts):
    """auvpolar_simulate with a buffer of exactly auvpolar_max_samples rows (policy byte 0)."""
    return call("simulate", bytes([LAWS[law]]), reals(s0), reals(p), reals(k), real(psi_d), opts, b"\x00")


def run_in_pieces(law, s0, p, k, psi_d, opts, max_steps):
    """auvpolar_run_start, then auvpolar_run_advance by max_steps until the end."""
    return call("run", bytes([LAWS[law]]), reals(s0), reals(p), reals(k), real(psi_d), opts, integer(max_steps))


def batch(law, rows, p, k, psi_d, opts):
    return call("simulate_batch", bytes([LAWS[law], len(rows), 0]), *(reals(r) for r in rows), reals(p), reals(k),
                real(psi_d), opts)


def adaptive_options(t_final, dt, e_stop, sample_dt, check_every, method="rk4", rtol=1e-6, atol=1e-9, h0=0.0,
                     max_steps=0):
    """The options, then the method byte, rtol, atol, h0 and max_steps (the harness's adaptive_options)."""
    return (options(t_final, dt, e_stop, sample_dt, check_every) + bytes([METHODS[method]]) + reals([rtol, atol, h0])
            + integer(max_steps))


def simulate_adaptive(law, s0, p, k, psi_d, opts):
    return call("simulate_adaptive", bytes([LAWS[law]]), reals(s0), reals(p), reals(k), real(psi_d), opts, b"\x00")


def batch_limited(law, rows, p, k, psi_d, opts, max_steps):
    return call("simulate_batch_limited", bytes([LAWS[law], len(rows), 0]), *(reals(r) for r in rows), reals(p),
                reals(k), real(psi_d), opts, integer(max_steps))


def conditions(p_truth, tau_max=math.inf, tau_rate_max=math.inf, vc=(0.0, 0.0), gm_tau=0.0, gm_sigma=0.0,
               noise_sigma=(0.0,) * 6, f_c=0.0, delay=0, hold_radius=0.0, seed=0, index=0):
    """<prefix>truth_options in the harness's truth_args order."""
    return (reals([tau_max] * 3) + reals([tau_rate_max] * 3) + reals(p_truth) + reals([*vc, gm_tau, gm_sigma])
            + reals(noise_sigma) + real(f_c) + integer(delay) + real(hold_radius) + integer(seed) + bytes([index]))


def truth_run(law, s0, p, k, psi_d, opts, cond, controls=True):
    return call("truth", bytes([LAWS[law]]), reals(s0), reals(p), reals(k), real(psi_d), opts, cond,
                bytes([1 if controls else 0]))


def issue21(p, k, s0):
    """The independent fuzzer's findings (tests/test_h21_clib_fuzz_findings.py runs the same inputs)."""
    ordinary = adaptive_options(1.0, 1e-3, 1e-3, 0.01, 10)
    ideal = conditions(p)
    near = [2e-4, 0.0, 0.1, 0.0, 0.0, 0.0]
    big_r = [*p[:2], 1e155, *p[3:]]
    stiff = [*k[:2], 1e3, 1e3, 1e3]
    # a random search's input (atol 1e300 in the fuzzer's): DOP853's dense output overflows at the instants
    over_s0 = [1.2477563124490642e+191, 3.0342748598467216e+45, 3.774354323072336e+50, -1.4342245272989597e+259,
               -1.8845096393956798e+304, -0.6830542873306261]
    over_p = [0.0014775095264000103, 0.5584657397153081, 0.31061406925612706, 0.0006989796930913625,
              0.2192800041402101, 0.25207249103045143]
    over_k = [0.00948032609877426, 0.0013318956696970093, 0.0036154499383502046, 62.53833182394425,
              0.016610392046588804]
    over_t = 1.24215394202458
    return {
        "truth-adaptive-method": truth_run("corrected", s0, p, k, 0.0,
                                           adaptive_options(1.0, 1e-3, 1e-3, 0.01, 10, "dopri5", rtol=1e-4), ideal),
        "batch-max-steps": batch_limited("corrected", [s0, [-v for v in s0], near], p, k, 0.0,
                                         options(1.0, 1e-3, 1e-3, 1.0, 10), 10),
        "truth-max-steps": truth_run("corrected", s0, p, k, 0.0,
                                     adaptive_options(1.0, 1e-3, 1e-3, 0.01, 10, max_steps=10), ideal),
        "adaptive-dense-overflow": simulate_adaptive("cartesian", over_s0, over_p, over_k, 0.0, adaptive_options(
            over_t, over_t, 1e-3, over_t / 16, 0, "dop853", rtol=0.3859151932864964, atol=8.747994416421733e+265,
            max_steps=2000)),
        "adaptive-atol-1e300": simulate_adaptive("corrected", s0, p, k, 0.0, adaptive_options(
            16.0, 16.0, 1e-3, 1.0, 0, "dop853", rtol=0.5, atol=1e300)),
        "truth-noise-dbl-max": call("truth_noise", conditions(p, noise_sigma=(DBL_MAX,) * 6), integer(0)),
        "truth-vc-nan": call("truth_vc", conditions(p, gm_tau=1e-300, gm_sigma=DBL_MAX), integer(1), real(1e-3)),
        "truth-energy-m-r-1e155": truth_run("corrected", s0, big_r, k, 0.0, ordinary, conditions(big_r)),
        "truth-abs-phi-psi-1e18": truth_run("cartesian", [s0[0], s0[1], 1e18, *s0[3:]], p, k, 0.0,
                                            adaptive_options(1e-3, 1e-3, 1e-3, 1e-3, 0), ideal),
        "truth-float-energy": truth_run("cartesian", s0, p, k, 0.0, adaptive_options(4.0, 2.0, 1e-3, 2.0, 0), ideal),
        "truth-mixed-control-row": truth_run("corrected", s0, p, k, 0.0, ordinary,
                                             conditions(p, noise_sigma=(0, 0, DBL_MAX, 0, 0, 0), f_c=1000.0)),
        # the same with an adaptive method: the update that measures psi = -inf left its measurement in
        # the last control row (the project's own fuzz target found it in CI)
        "truth-mixed-control-row-adaptive": truth_run(
            "corrected", s0, p, k, 0.0, adaptive_options(1.0, 1e-3, 1e-3, 0.01, 10, "dopri5"),
            conditions(p, noise_sigma=(0, 0, DBL_MAX, 0, 0, 0), f_c=1000.0)),
        # the truth plant's derivative overflows at s0 (a subnormal m_r of the water): the run's result,
        # not a check's refusal (the project's own fuzz target found it)
        "truth-plant-overflows-at-the-start": truth_run(
            "cartesian", [s0[0], s0[1], 1e18, *s0[3:]], p, k, 0.0, adaptive_options(1e-3, 1e-3, 1e-3, 1e-3, 0),
            conditions([p[0], p[1], 5.3078668119807746e-315, 5.2998088236266445e-315, 1.6331577773877593e+209, p[5]])),
        # the stiffness test fires on the step that reaches this e_stop (tests/test_h21_clib_fuzz_findings.py)
        "auto-switch-on-the-arrival-step": simulate_adaptive("paper", s0, p, stiff, 0.0, adaptive_options(
            60.0, 60.0, 98.55561699740326, 60.0, 0, "auto", rtol=1e-4, atol=1e-9)),
        "section4-truth-all-on": truth_run("corrected", s0, p, k, 0.0, adaptive_options(3.0, 1e-3, 1e-3, 0.01, 10),
                                           conditions([v * 1.1 for v in p], tau_max=60.0, tau_rate_max=600.0,
                                                      vc=(0.2, -0.1), gm_tau=5.0, gm_sigma=0.05,
                                                      noise_sigma=(0.01,) * 6, f_c=50.0, delay=1, seed=7, index=3)),
        "section4-dopri5": simulate_adaptive("corrected", s0, p, k, 0.0, adaptive_options(
            10.0, 10.0, 1e-3, 0.1, 0, "dopri5")),
        # found by the project's own fuzz target in CI: a diverging truth run under auto with max_steps
        # 536871056 takes its half a billion tiny steps (minutes); the harness now caps the attempts of
        # truth runs at ATTEMPT_CAP as it does for the ideal adaptive runs. The fuzzer's raw bytes: the
        # divergence depends on its odd parameters
        "truth-adaptive-max-steps-above-cap": bytes.fromhex(
            "1100020000000000490000c000e5fb840590a655c00066732d3852c1d03f000000000000000840000000000000003f00"
            "f0000000000000004200992a1895d409f23f002063ee5a423efe3f00ebe2361ac05bc03f0083c0caa145b6a33f009be6"
            "1da7e848be3f00d200de02098a9f00000000003f0000f03f00000000000000f03f000000000000000840000000000000"
            "00004000000000000000f03f00000000000000000000000000000023104000000800000000004000fca9f1d24d62503f"
            "0000000000000000400000000000008dedb5756e6b6e6f776e207374617475733e0095d626e80b2e113e000000000000"
            "000000009000002000000000000000f07f00000000000000f07f00000000000000f05f00000000000000f07f00000000"
            "000000f07f00000000000000f07f00992a1895d409f23f002063ee5a423efe3f00ebe2361ac05bc03f0083c0caa145b6"
            "a33f009be61da7e8e7be3f00d200de02098a9f3f00000000000000000000000000000000000000000000000300000000"
            "0000000000000000000000000000000000000000001a00000000000000000000e03f009c750088bce4377e0000000000"
            "0000000000000000000000000000000000000000000000000000000000000000000000000000000000000001"
        ),
        # station keeping: the run goes on after the arrival and measures the hold
        **{f"truth-hold-{method}": truth_run("cartesian", [-0.05, 0.02, 0.3, 0.0, 0.0, 0.0], p, k, 0.0,
                                             adaptive_options(8.0, 1e-3, 1e-3, 0.05, 10, method),
                                             conditions(p, tau_max=60.0, hold_radius=2e-3))
           for method in ("rk4", "dop853")},
    }


def seeds():
    p, k, s0, xi0 = section4()
    ordinary = options(1.0, 1e-3, 1e-3, 0.01, 10)
    far = [1e160, 0.0, 0.0, 0.0, 0.0, 0.0]
    return {
        # issue 8.1: the sampling tolerance writes row 102 into a buffer of auvpolar_max_samples = 101
        "heap-overflow-sampling": simulate("paper", s0, p, k, 0.0,
                                           options(1.0000000000001, 1e-3, 1e-3, 0.010000000000005, 10)),
        # 8.2: t_final / sample_dt = inf: auvpolar_max_samples says 0 and a 0-row buffer is accepted
        "max-samples-inf-quotient": simulate("cartesian", s0, p, k, 0.0, options(1e300, 1e297, 1e-3, 1e-300, 0)),
        "max-samples-inf-quotient-float": simulate("cartesian", s0, p, k, 0.0, options(1e30, 1e27, 1e-3, 1e-300, 0)),
        "check-run-inf-quotient": call("check_run", bytes([LAWS["cartesian"]]), reals(s0), reals(p), reals(k),
                                       real(0.0), options(1e300, 1e297, 1e-3, 1e-300, 0)),
        # 8.2: t_final / sample_dt = 1e20 > LONG_MAX: an undefined float-to-integer cast
        "max-samples-above-long-max": call("max_samples", options(1e6, 1e-3, 1e-3, 1e-14, 0)),
        # 8.3: dt far beyond t_final: the tolerance 1e-9 dt drives the sampling loop (a float build
        # refuses 1e300 as infinite, so 1e30 too)
        "hang-dt-1e300": simulate("paper", s0, p, k, 0.0, options(1.0, 1e300, 1e-3, 0.01, 0)),
        "hang-dt-1e30": simulate("paper", s0, p, k, 0.0, options(1.0, 1e30, 1e-3, 0.01, 0)),
        # 8.4: e = sqrt(x^2 + y^2) overflows: status 0 with e_end = inf, to_polar refuses finite s
        "e-overflow-simulate": simulate("cartesian", far, p, k, 0.0, options(1e-3, 1e-3, 1e-3, 1e-3, 0)),
        "e-overflow-simulate-float": simulate("cartesian", [1e20, 0.0, 0.0, 0.0, 0.0, 0.0], p, k, 0.0,
                                              options(1e-3, 1e-3, 1e-3, 1e-3, 0)),
        "e-overflow-to-polar": call("to_polar", reals(far)),
        "e-overflow-to-polar-float": call("to_polar", reals([1e20, 0.0, 0.0, 0.0, 0.0, 0.0])),
        # 8.4: phi = -pi although the header promises (-pi, pi]
        "to-polar-phi-minus-pi": call("to_polar", reals([1.0, -0.0, 0.0, 0.0, 0.0, 0.0])),
        # 8.5: check_every at the top of int
        "check-every-int-max": simulate("corrected", s0, p, k, 0.0, options(1.0, 1e-3, 1e-3, 0.01, INT_MAX)),
        "check-every-int-max-1": simulate("paper", s0, p, k, 0.0, options(1.0, 1e-3, 1e-3, 0.01, INT_MAX - 1)),
        "heap-overflow-sampling-in-pieces": run_in_pieces(
            "paper", s0, p, k, 0.0, options(1.0000000000001, 1e-3, 1e-3, 0.010000000000005, 10), 7),
        # found by the fuzzer: a NaN in two[1] is overwritten by the next component's 0 (estimate 0: "passes")
        "doubling-norm-nan": call("doubling_norm", reals(s0), reals([s0[0], math.nan, *s0[2:]]), real(1e-6)),
        # ordinary Section 4 calls
        "section4-simulate-paper": simulate("paper", s0, p, k, 0.0, ordinary),
        "section4-simulate-cartesian": simulate("cartesian", s0, p, k, 0.3, ordinary),
        "section4-tau-paper": call("tau_paper", reals(xi0), reals(p), reals(k)),
        "section4-tau-corrected": call("tau_corrected", reals(xi0), reals(p), reals(k)),
        "section4-tau-cartesian": call("tau_cartesian", reals(s0), reals(p), reals(k), real(0.3)),
        "section4-plant": call("plant", reals(s0), reals([1.0, -2.0, 0.5]), reals(p)),
        "section4-rk4-step": call("rk4_step", bytes([LAWS["corrected"]]), reals(s0), reals(p), reals(k), real(0.0),
                                  real(1e-3)),
        "section4-check-run": call("check_run", bytes([LAWS["paper"]]), reals(s0), reals(p), reals(k), real(0.0),
                                   ordinary),
        "section4-max-samples": call("max_samples", ordinary),
        "section4-doubling-norm": call("doubling_norm", reals(s0), reals([v * (1 + 1e-9) for v in s0]), real(1e-6)),
        "section4-batch": batch("paper", [s0, [-v for v in s0], [s0[0] / 2, s0[1], 0.0, 0.0, 0.0, 0.0]], p, k, 0.0,
                                options(1.0, 1e-2, 1e-3, 1.0, 10)),
        "section4-schedule-of": call("schedule_of", ordinary),
        "section4-run-in-pieces": run_in_pieces("corrected", s0, p, k, 0.0, ordinary, 100),
        "run-size": call("run_size"),
        "strerror": call("strerror", integer(8)),
        **issue21(p, k, s0),
    }


def main(folder):
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    for name, data in seeds().items():
        (out / name).write_bytes(data)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).parent / "seeds")
