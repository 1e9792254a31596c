"""The tests `make test` leaves to `make test-slow`: each costs more than about 5 s (or shares a module
fixture that does) on one core of the project's 2-core machine, setup included (measured with
`pytest -n auto --dist loadfile --durations=50`), with why. An entry is a test file, or a file and a
test (every parametrization of it). conftest.py marks them `slow` at collection; a test file may
also mark a test itself with @pytest.mark.slow. CI runs both halves (.ci/run: make test, then
make test-slow)."""

SLOW = {
    # derivations and whole-spec rebuilds
    "test_codegen_cross.py": "derives twice for byte equality, builds both C types against mpmath (~3 min)",
    "test_spec_registry.py::test_a_fourth_law_reaches_the_manifest_casadi_and_c": "derives a four-law spec (~40 s)",
    "test_spec_api.py::test_the_base_spec_of_the_bad_cases_is_good": "derives the base spec (~15 s)",
    "test_derivation_proofs.py": "derives Section 4's spec and a perturbed model (~2.5 min)",
    "test_derivation_generated.py": "derives specs/yang.py in full for the freshness checks (~40 s)",
    "test_bluerov2_model.py": "derives specs/bluerov2.py (~35 s)",
    "test_tau_fast_path_classes.py": "one derivation per clause, every status class on both specs (~1 min)",
    "test_codegen_casadi.py": "every CasADi function against mpmath on dense grids (~4 min)",
    "test_codegen_c.py": "the C against mpmath, -Werror builds, the Makefile's examples (~1 min)",
    "test_cli_derive.py": "auvpolar derive in child processes (~35 s)",
    "test_api_control.py::test_a_users_own_law_from_a_spec": "derives examples/weighted.py (~35 s)",
    "test_control_controller_states.py": ("derives examples/adaptive_current.py and examples/pid.py (~30 s); the PID "
                                          "loop's 20 s response through python-control (~60 s)"),
    "test_spec_api.py::test_off_diagonal_mass_and_quadratic_damping_derive_and_hold": "a derivation",
    "test_docs_executed.py::test_every_python_block_runs": ("runs the tutorial's and the docs' code: a derivation, a "
                                                            "campaign, a tune, FMUs (~2.5 min)"),
    "test_tutorial_notebook.py::test_the_notebook_runs_in_a_kernel_of_this_venv": (
        "docs/tutorial.ipynb in a kernel: the tutorial's derivation, campaign, tune and FMU (~2 min)"),
    "test_fastmath_atan2.py::test_the_proofs_hold_as_derive_runs_them": "the atan2 kernel's proofs",
    "test_fastmath_atan2.py::test_the_proof_fails_where_it_should": "the same proofs, perturbed",
    "test_fastmath.py::test_the_least_reduced_argument_is_a_lower_bound": "a search over every double exponent",
    "test_h21_derive_out.py::test_freshness_compares_with_the_spec_it_is_given": "two derivations (~30 s)",
    "test_h21_derive_budget.py::test_progress_names_each_stage_and_obligation": "a full derivation (~30 s)",
    "test_h21_clib_constraints.py": "derives two specs with a symbolic mass matrix (~20 s)",
    "test_h22_offdiag_mass_constraint.py": "derives an off-diagonal-mass spec (~50 s)",
    "test_truth_kinematic_current.py": "derives tests/kinematic_current_spec.py, builds its C, a Dask campaign (~45 s)",
    "test_certify_saturated.py::test_section4s_certified_shell_survives_a_search_for_a_counterexample_and_is_near_the_true_level":
        "the saturated shell's whole bisection (about 10 levels of up to 4e6 boxes) and an SLSQP search (~3-7 min)",
    "test_certify_interval.py::test_section4_cartesian_within_ten_percent_of_the_s_lemma":
        "derives Section 4's spec, the S-lemma's and the interval method's bisections (~1 min)",
    "test_certify_interval.py::test_the_bluerov2_cartesian_level_where_z3_decides_none":
        "the BlueROV2's spec, the interval method's bisection (~40 s)",
    "test_bluerov2_current.py": ("derives examples/bluerov2_current.py (~5 min; a broken copy is refused first) and "
                                 "yang_current.py (~30 s), truth runs"),
    "test_truth_controller_states.py": ("derives examples/pid.py, pid_bluerov2.py and integral_backstepping.py, "
                                        "builds their C, two Dask campaigns (~2 min)"),
    # C builds beyond the one cached library: sanitizers, fuzzers, cross compilers, strict warnings
    "test_truth_hardening.py": "ASan/UBSan builds of the truth plant (~1.5 min)",
    "test_c_hardening.py": "ASan/UBSan builds and clang builds of the library (~1.5 min)",
    "test_c_adaptive.py::test_final_state_and_arrival_against_scipy": "scipy references at 1e-12",
    "test_truth_reference.py::test_the_adaptive_c_is_the_reference_on_the_whole_campaign_grid":
        "DOP853 references at rtol 1e-12 and 1e-11 of the campaign's laws and conditions over 60 s (~60 s)",
    "test_c_adaptive_inline.py": "inline builds against CasADi's kernels, bit for bit",
    "test_c_inline_kernels.py": "inline builds under gcc and clang",
    "test_bluerov2_runs.py": "the BlueROV2 Heavy's C, strict under both compilers, and its runs",
    "test_examples_weighted.py": "the weighted example against its oracle",
    "test_examples_bounded.py": ("derives examples/bounded.py and a law that fails its demand bounds, runs both "
                                 "backends (~4 min)"),
    "test_fmu_export.py": "FMUs built, validated by fmpy, rebuilt from their sources",
    "test_fmu_controller_states.py": ("derives examples/pid.py (~20 s), builds its four FMUs; the controller "
                                      "co-simulated with a DOP853 plant against CasADi (~25 s per FMI version)"),
    "test_h21_fmu_scenario_keys.py": "an FMU export per scenario key (~1 min)",
    "test_h21_runtime_backend.py::test_cc_with_flags_builds_into_xdg_cache_home": "a fresh C build",
    "test_h21_runtime_backend.py::test_export_fmu_takes_cc_with_flags": "a fresh FMU build",
    "test_bench_correctness.py::test_timing_loops_compute_the_forces": "the bench's timing loops",
    "test_fuzz_c.py": "builds both libFuzzer targets and fuzzes 30 s per build",
    "test_c_adaptive.py::test_adaptive_loop_under_the_sanitizers": "an ASan/UBSan build (~40 s)",
    "test_c_adaptive.py::test_adaptive_batch_under_the_sanitizers": "the same sanitized build",
    "test_examples_c.py": "each example's C, strict under gcc and clang, and RK4 against the oracle (~3 min)",
    "test_c_controller_states.py": ("derives three examples with controller states, builds their C strictly "
                                    "(gcc, clang, float) and runs both backends (~2 min)"),
    "test_examples_current.py": "the current example against its oracle on both backends",
    "test_examples_aicardi.py": "the Aicardi example against its oracle",
    "test_c_aarch64.py": "aarch64 builds run under qemu",
    "test_fastmath_fma.py": "x86-64-v3 builds under gcc and clang",
    "test_codegen_link.py": "static archives linked under both compilers",
    "test_h21_tests_toolchains.py": "whole test files re-run in child pytest sessions without clang",
    # processes, clusters, solvers
    "test_certify.py": "z3 level searches",
    "test_certify_slemma.py::test_cartesian_level_below_the_true_one_and_close":
        "builds Section 4's context, the S-lemma's bisection and an SLSQP search (~30 s)",
    "test_campaign.py::test_same_rows_for_any_workers_and_chunking": "LocalClusters of 1 and 2 workers",
    "test_campaign_conditions.py::test_rows_against_truth_single_runs": "a campaign and its rows run one by one",
    "test_h21_campaign_lock.py": "two campaigns at once on one folder, a killed one",
    "test_h21_campaign_resume.py": "campaigns resumed after damage to their chunks",
    "test_h21_campaign_workers.py::test_a_killed_scheduler_gives_one_message_and_no_traceback": "a scheduler killed",
    "test_h21_cli_certify.py::test_scenario_timeout_above_the_cap_is_exit_2": "a z3 run",
    "test_cli_hardening.py::test_ctrl_c_in_a_real_process_exits_130_with_the_samples_so_far": "a child interrupted",
    "test_cli_simulate.py::test_runtime_never_imports_sympy": "every command in a child process",
    "test_campaign_cluster.py": "a Dask scheduler and workers, killed and resumed",
    "test_campaign.py::test_unreachable_scheduler_within_10_s": "waits out a 10 s connect timeout",
    "test_campaign_robustness.py::test_a_sweep_tabulates_each_values_rows": "six small campaigns, twice",
    "test_html_report.py::test_the_page_loads_offline_with_its_plots_and_maths":
        "headless Chromium started and report.html (plotly.js inlined, 5 MB) loaded (~10 s)",
    "test_html_report.py::test_hovering_a_point_shows_its_values": "the same browser and page",
    "test_html_report.py::test_a_law_clicked_in_the_legend_is_hidden_in_every_row": "the same browser and page",
    "test_html_report.py::test_certify_draws_its_campaigns_starts_and_the_certified_set":
        "two certify campaigns, each a LocalCluster in a child process, and their pages (~40 s)",
    "test_html_report.py::test_a_clicked_cell_lists_its_runs":
        "a campaign on a LocalCluster, its page in Chromium (~20 s)",
    "test_html_report.py::test_a_cell_beyond_the_listing_cap_lists_its_lowest_indices_and_says_so":
        "the same campaign's page, written again with a cap of one run per cell, in Chromium (~5 s)",
    "test_tune.py::test_a_tune_scores_its_trials_from_their_rows_resumes_and_refuses_another":
        "eight small campaigns on a LocalCluster (~20 s)",
    "test_mcap_log.py::test_campaign_log_end_to_end": "a campaign with --log mcap on a LocalCluster (~7 s)",
    # controller states: each derives an example spec (10-25 s) or runs it (3-7 s)
    "test_controller_states.py::test_the_current_estimate_is_proved_against_the_current_it_cannot_see":
        "derives examples/adaptive_current.py (~15 s)",
    "test_controller_states.py::test_integral_action_is_proved_and_the_textbook_integrator_and_no_integrator_are_not":
        "derives examples/integral_backstepping.py (~25 s)",
    "test_controller_states.py::test_every_law_reads_only_what_it_knows": "the two derivations above",
    "test_controller_states.py::test_integral_action_holds_position_in_the_current_and_no_integrator_keeps_an_offset":
        "a derivation and two 80 s runs on casadi (~7 s)",
    "test_controller_states.py::test_the_estimate_converges_to_the_current": "a derivation and a 60 s run",
    "test_controller_states.py::test_the_pid_is_locally_stable_where_its_eigenvalues_say": "derives examples/pid.py",
    # figures for a paper: PNG at 300 dpi and PDFs with embedded fonts, campaign folders re-run for envelopes
    "test_figures_publication.py::test_formats_svg_parses_pdf_has_one_page_each": "PNG, SVG, PDF of two figures (~7 s)",
    "test_figures_publication.py::test_arrival_times_and_envelopes_have_units": "a campaign and its envelopes (~6 s)",
    "test_figures_publication.py::test_the_manifest_lists_every_figure_written": "simulate, sweep in SVG, PDF (~6 s)",
}


def is_slow(nodeid):
    """True when a test's node id (tests/test_x.py::test_y[param]) is in SLOW, by file or by test."""
    path, _, name = nodeid.partition("::")
    file = path.rsplit("/", 1)[-1]
    test = name.split("[", 1)[0]
    return file in SLOW or f"{file}::{test}" in SLOW
