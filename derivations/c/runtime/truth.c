/* The truth plant's loop, checks, generator and metrics, the same for every spec: written once
 * here and copied as they are into <stem>_truth.c, after the spec's part
 * (derivations/c/templates/truth.c.j2: SINGULAR, TRUTH_TO_POLAR, HALF_OPEN_TINY and the kernel calls
 * law_tau and plant_of). Every prefixed name is P_(name) or MP_(NAME) (<stem>_private.h), so the
 * symbols are the spec's own. */
#if TRUTH_XC
/* A spec whose laws carry controller states x_c (the controller's memory): the state is x = (s, x_c),
 * NX_[law] wide, stepped with s. (The runtime's `#if TRUTH_XC` parts: derivations/c/render.py's
 * _runtime_text keeps one branch of each for the spec, with no directive.) */
#endif

#define PI_ 3.14159265358979323846
/* a step that ends within SAMPLE_TOL dt before a sampling instant counts as at it (as P_(simulate)) */
#define SAMPLE_TOL 1e-9
/* 1/(f_c dt) is a whole number when it is within this relative distance of one */
#define PERIOD_TOL 1e-9

/* ------------------------------------------------------------------ the counter-based generator */
/* splitmix64 (Steele, Lea, Flood 2014) as a hash: each draw is a function of (seed, index,
 * stream, counter, slot) alone, so no trajectory sees another's draws or the batch's split. */
static uint64_t mix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

enum { STREAM_NOISE = 1, STREAM_CURRENT = 2 };

static uint64_t bits(const P_(truth_options) *tr, uint64_t stream, uint64_t counter, uint64_t slot) {
  uint64_t key = mix(mix((uint64_t)tr->seed) ^ (uint64_t)tr->index);
  return mix(mix(mix(key + stream) + counter) + slot);
}

/* a standard normal by Box-Muller: u1 in (0, 1) never 0, so no loop and no log(0) */
static double normal(const P_(truth_options) *tr, uint64_t stream, uint64_t counter, uint64_t slot) {
  double u1 = ((double)(bits(tr, stream, counter, 2 * slot) >> 11) + 0.5) * 0x1.0p-53;
  double u2 = (double)(bits(tr, stream, counter, 2 * slot + 1) >> 11) * 0x1.0p-53;
  return sqrt(-2.0 * log(u1)) * cos(2.0 * PI_ * u2);
}

static void noise_of(const P_(truth_options) *tr, long j, double noise[MP_(NS)]) {
  int i;
  for (i = 0; i < MP_(NS); ++i)
    noise[i] = tr->noise_sigma[i] > 0 ? tr->noise_sigma[i] * normal(tr, STREAM_NOISE, (uint64_t)j, (uint64_t)i) : 0.0;
}

/* V_c's deviation b from its mean: b_0 from the stationary law N(0, gm_sigma^2), then the
 * exact discretization of b_dot = -b / gm_tau + w over a step of h: b' = a b + sigma sqrt(1 - a^2) n. */
static void current_start(const P_(truth_options) *tr, double b[2]) {
  int i;
  for (i = 0; i < 2; ++i)
    b[i] = tr->gm_tau > 0 && tr->gm_sigma > 0 ? tr->gm_sigma * normal(tr, STREAM_CURRENT, 0, (uint64_t)i) : 0.0;
}

static void current_next(const P_(truth_options) *tr, long n, double h, const double b[2], double out[2]) {
  double a;
  int i;
  if (!(tr->gm_tau > 0) || !(tr->gm_sigma > 0)) { out[0] = b[0]; out[1] = b[1]; return; }
  a = exp(-h / tr->gm_tau);
  for (i = 0; i < 2; ++i)
    out[i] = a * b[i] + tr->gm_sigma * sqrt(1.0 - a * a) * normal(tr, STREAM_CURRENT, (uint64_t)n, (uint64_t)i);
}

static int all_finite_(const P_(real) *a, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(a[i])) return 0;
  return 1;
}

int P_(truth_plant)(const P_(real) s[MP_(NS)], const P_(real) tau[MP_(NTAU)], const P_(real) p[MP_(NP)],
    const P_(real) vc[2], const P_(real) vc_dot[2], P_(real) s_dot[MP_(NS)]) {
  P_(real) out[MP_(NS)], chk[MP_(NS)];
  int rc;
  if (!s || !tau || !p || !vc || !vc_dot || !s_dot) return MP_(ERR_ARG);
  rc = P_(plant)(s, tau, p, chk);    /* the same checks of s, tau and p as the ideal plant */
  if (rc) return rc;
  if (!all_finite_(vc, 2) || !all_finite_(vc_dot, 2)) return MP_(ERR_NONFINITE_INPUT);
  rc = plant_of(s, tau, p, vc, vc_dot, out);
  if (rc || !all_finite_(out, MP_(NS))) return MP_(ERR_NONFINITE_RESULT);
  memcpy(s_dot, out, sizeof out);
  return MP_(OK);
}

/* ------------------------------------------------------------------ checks */
/* The control period in steps (0: continuous), for checked options. */
static long period_steps(const P_(truth_options) *tr, const P_(sim_options) *opt) {
  double q;
  if (!(tr->f_c > 0)) return 0;
  q = 1.0 / (tr->f_c * opt->dt);
  return (long)floor(q + 0.5);
}

static int check_truth(const P_(real) s0[MP_(NS)], const P_(truth_options) *tr, const P_(sim_options) *opt) {
  P_(real) zero[MP_(NTAU)], chk[MP_(NS)];
  double q, n_c;
  int i, rc;
  memset(zero, 0, sizeof zero);
  rc = P_(plant)(s0, zero, tr->p_truth, chk);   /* p_truth: finite and within the model's constraints */
  /* a plant that overflows at s0 (a tiny mass) is the run's result, not a bad input: the run
   * writes its start row and stops with that status */
  if (rc && rc != MP_(ERR_NONFINITE_RESULT)) return rc;
  for (i = 0; i < MP_(NTAU); ++i)
    if (!(tr->tau_max[i] > 0)) return MP_(ERR_TAU_MAX);
  if (!(isfinite(tr->f_c) && tr->f_c >= 0)) return MP_(ERR_F_C);
  for (i = 0; i < MP_(NTAU); ++i)
    if (!(tr->tau_rate_max[i] > 0) || (isfinite(tr->tau_rate_max[i]) && !(tr->f_c > 0))) return MP_(ERR_TAU_RATE_MAX);
  if (!isfinite(tr->vc_x) || !isfinite(tr->vc_y)) return MP_(ERR_VC);
  if (!(isfinite(tr->gm_tau) && tr->gm_tau >= 0)) return MP_(ERR_GM_TAU);
  if (!(isfinite(tr->gm_sigma) && tr->gm_sigma >= 0) || (tr->gm_tau == 0 && tr->gm_sigma != 0)) return MP_(ERR_GM_SIGMA);
  for (i = 0; i < MP_(NS); ++i)
    if (!(isfinite(tr->noise_sigma[i]) && tr->noise_sigma[i] >= 0)) return MP_(ERR_NOISE_SIGMA);
  if (tr->f_c > 0) {
    q = 1.0 / (tr->f_c * opt->dt);         /* steps per control period */
    if (!(q <= MP_(MAX_STEPS))) return MP_(ERR_F_C);
    n_c = floor(q + 0.5);
    if (!(n_c >= 1) || !(fabs(q - n_c) <= PERIOD_TOL * n_c)) return MP_(ERR_F_C);
  }
  if (tr->delay != 0 && tr->delay != 1) return MP_(ERR_DELAY);
  if (tr->delay == 1 && !(tr->f_c > 0)) return MP_(ERR_DELAY);
  if (tr->hold_radius != 0 && !(isfinite(tr->hold_radius) && tr->hold_radius >= opt->e_stop))
    return MP_(ERR_HOLD_RADIUS);
  return MP_(OK);
}

#if TRUTH_XC
int P_(truth_check)(int law, const P_(real) *s0, const P_(real) p_nominal[MP_(NP)],
#else
int P_(truth_check)(int law, const P_(real) s0[MP_(NS)], const P_(real) p_nominal[MP_(NP)],
#endif
    const P_(real) *k, const P_(real) *in, const P_(truth_options) *truth, const P_(sim_options) *opt) {
  int rc = P_(check_run)(law, s0, p_nominal, k, in, opt);
  if (rc) return rc;
  if (!truth) return MP_(ERR_ARG);
  /* RK4 at dt, or an explicit pair (dopri5, dop853, auto) between the controller's instants; the
   * truth plant has no Jacobian for RODAS4 */
  if (opt->method == MP_(METHOD_RODAS4)) return MP_(ERR_TRUTH_METHOD);
  if (opt->method != MP_(METHOD_RK4)) {    /* the adaptive runs keep the dt grid of the noise and the current */
    P_(sim_options) grid = *opt;
    P_(schedule) sched;
    grid.method = MP_(METHOD_RK4);
    grid.check_every = 0;
    rc = P_(schedule_of)(&grid, &sched);
    if (rc) return rc;
  }
  return check_truth(s0, truth, opt);
}

/* ------------------------------------------------------------------ one trajectory */
typedef struct {
  int law;
  const P_(real) *p, *k, *in;
  const P_(truth_options) *tr;
  long n_c;                           /* steps per control period; 0: continuous */
  double noise[MP_(NS)];           /* of this update (continuous: of this step) */
  P_(real) cmd[MP_(NTAU)];      /* the last command the law gave (0 before the first) */
  long n_held, n_updates;
#if TRUTH_XC
  int nx, nxc;                        /* the law's width of x = (s, x_c) and of x_c */
  P_(real) xc_dot[MP_(NX_MAX) - MP_(NS)];   /* x_c's rates at the last evaluation (0 when held) */
#endif
} loop;

#if TRUTH_XC
/* The law at the measured state s + noise and the controller's memory x_c = x[NS..] (never measured:
 * the controller holds it); below E_MIN for a singular law the last command is kept (and counted)
 * and x_c's rates are 0. meas receives the measured s, lp->xc_dot x_c's rates there. */
static int command(loop *lp, const P_(real) *x, P_(real) meas[MP_(NS)]) {
  P_(real) out[MP_(NTAU)], rate[MP_(NX_MAX) - MP_(NS)];
  int i, rc;
  for (i = 0; i < MP_(NS); ++i) meas[i] = (P_(real))((double)x[i] + lp->noise[i]);
  ++lp->n_updates;
  memset(lp->xc_dot, 0, sizeof lp->xc_dot);
  if (SINGULAR[lp->law] && !(hypot(meas[0], meas[1]) >= MP_(E_MIN))) { ++lp->n_held; return MP_(OK); }
  rc = law_tau(lp->law, meas, x + MP_(NS), lp->p, lp->k, lp->in, out);
  if (rc || !all_finite_(out, MP_(NTAU))) return MP_(ERR_NONFINITE_RESULT);
  rc = law_xc_dot(lp->law, meas, x + MP_(NS), lp->p, lp->k, lp->in, rate);
  if (rc || !all_finite_(rate, lp->nxc)) return MP_(ERR_NONFINITE_RESULT);
  memcpy(lp->cmd, out, sizeof out);
  memcpy(lp->xc_dot, rate, sizeof rate[0] * (size_t)lp->nxc);
  return MP_(OK);
}
#else
/* The law at the measured state x + noise; below E_MIN for a singular law the last command is
 * kept (and counted). meas receives the measured state. */
static int command(loop *lp, const P_(real) x[MP_(NS)], P_(real) meas[MP_(NS)]) {
  P_(real) out[MP_(NTAU)];
  int i, rc;
  for (i = 0; i < MP_(NS); ++i) meas[i] = (P_(real))((double)x[i] + lp->noise[i]);
  ++lp->n_updates;
  if (SINGULAR[lp->law] && !(hypot(meas[0], meas[1]) >= MP_(E_MIN))) { ++lp->n_held; return MP_(OK); }
  rc = law_tau(lp->law, meas, lp->p, lp->k, lp->in, out);
  if (rc || !all_finite_(out, MP_(NTAU))) return MP_(ERR_NONFINITE_RESULT);
  memcpy(lp->cmd, out, sizeof out);
  return MP_(OK);
}
#endif

/* saturation; sat[i] = 1 where it clipped */
static void saturate(const P_(truth_options) *tr, P_(real) tau[MP_(NTAU)], int sat[MP_(NTAU)]) {
  int i;
  for (i = 0; i < MP_(NTAU); ++i) {
    sat[i] = 0;
    if ((double)tau[i] > tr->tau_max[i]) { tau[i] = (P_(real))tr->tau_max[i]; sat[i] = 1; }
    else if ((double)tau[i] < -tr->tau_max[i]) { tau[i] = (P_(real))-tr->tau_max[i]; sat[i] = 1; }
  }
}

/* The controller's update j at the sampling instant (t = j n_c dt): measure x's s with noise j,
 * command, delay, rate-limit, saturate; applied and pending are the held and the delayed forces,
 * prev the forces before (for the total variation), sat the clip flags. xc_next (a law with
 * controller states) receives x_c,k+1 = x_c,k + T_c x_c_dot, forward Euler at the period T_c. */
static int control_update(loop *lp, const P_(sim_options) *opt, long j, const P_(real) *x, P_(real) meas[MP_(NS)],
                          P_(real) applied[MP_(NTAU)], P_(real) pending[MP_(NTAU)], const P_(real) prev[MP_(NTAU)],
                          int sat[MP_(NTAU)], P_(truth_metrics) *m, int *first, P_(real) *xc_next) {
  const P_(truth_options) *tr = lp->tr;
  double limit, d;
  int i;
  noise_of(tr, j, lp->noise);
  if (command(lp, x, meas)) return MP_(ERR_NONFINITE_RESULT);
#if TRUTH_XC
  /* the controller's memory: forward Euler at its period T_c = n_c dt, held until the next update */
  for (i = 0; i < lp->nxc; ++i)
    xc_next[i] = (P_(real))((double)x[MP_(NS) + i] + (double)lp->n_c * opt->dt * (double)lp->xc_dot[i]);
  if (!all_finite_(xc_next, lp->nxc)) return MP_(ERR_NONFINITE_RESULT);
#else
  (void)xc_next;
#endif
  for (i = 0; i < MP_(NTAU); ++i) {
    P_(real) want = tr->delay ? pending[i] : lp->cmd[i];
    limit = tr->tau_rate_max[i] * (double)lp->n_c * opt->dt;   /* INFINITY: no rate limit */
    d = (double)want - (double)applied[i];
    if (d > limit) d = limit;
    if (d < -limit) d = -limit;
    applied[i] = (P_(real))((double)applied[i] + d);
    pending[i] = lp->cmd[i];
  }
  saturate(tr, applied, sat);
  for (i = 0; i < MP_(NTAU) && !*first; ++i) m->tv[i] += fabs((double)applied[i] - (double)prev[i]);
  for (i = 0; i < MP_(NTAU); ++i)
    if (fabs((double)applied[i]) > m->peak[i]) m->peak[i] = fabs((double)applied[i]);
  *first = 0;
  return MP_(OK);
}

/* One RK4 step of h from x (V_c = vc0 + vc_dot (t - t0) over it); tau_held when sampled, else the
 * law in every stage (stage_tau[4][NTAU] and stage_sat[4][NTAU] receive the applied values). */
#if TRUTH_XC
/* x = (s, x_c): sampled, x_c is held (its rates 0: the update writes x_c,k+1 after the step);
 * continuous, x_c's rates at each stage's measured state join the plant's in the same stages. */
static int rk4(loop *lp, const P_(real) x[MP_(NX_MAX)], double h, const double vc0[2], const double vcd[2],
               const P_(real) *tau_held, P_(real) stage_tau[4][MP_(NTAU)], int stage_sat[4][MP_(NTAU)],
               P_(real) meas0[MP_(NS)], P_(real) out[MP_(NX_MAX)]) {
  static const double C[4] = {0.0, 0.5, 0.5, 1.0};
  P_(real) kk[4][MP_(NX_MAX)], xs[MP_(NX_MAX)], tau[MP_(NTAU)], meas[MP_(NS)], vc[2], vd[2];
  int st, i, rc, sat[MP_(NTAU)];
  vd[0] = (P_(real))vcd[0];
  vd[1] = (P_(real))vcd[1];
  for (st = 0; st < 4; ++st) {
    for (i = 0; i < lp->nx; ++i)
      xs[i] = st == 0 ? x[i] : (P_(real))(x[i] + (C[st] * h) * kk[st - 1][i]);
#else
static int rk4(loop *lp, const P_(real) x[MP_(NS)], double h, const double vc0[2], const double vcd[2],
               const P_(real) *tau_held, P_(real) stage_tau[4][MP_(NTAU)], int stage_sat[4][MP_(NTAU)],
               P_(real) meas0[MP_(NS)], P_(real) out[MP_(NS)]) {
  static const double C[4] = {0.0, 0.5, 0.5, 1.0};
  P_(real) kk[4][MP_(NS)], xs[MP_(NS)], tau[MP_(NTAU)], meas[MP_(NS)], vc[2], vd[2];
  int st, i, rc, sat[MP_(NTAU)];
  vd[0] = (P_(real))vcd[0];
  vd[1] = (P_(real))vcd[1];
  for (st = 0; st < 4; ++st) {
    for (i = 0; i < MP_(NS); ++i)
      xs[i] = st == 0 ? x[i] : (P_(real))(x[i] + (C[st] * h) * kk[st - 1][i]);
#endif
    vc[0] = (P_(real))(vc0[0] + vcd[0] * C[st] * h);
    vc[1] = (P_(real))(vc0[1] + vcd[1] * C[st] * h);
    if (tau_held) memcpy(tau, tau_held, sizeof tau);
    else {
      rc = command(lp, xs, meas);
      if (rc) return rc;
      if (st == 0 && meas0) memcpy(meas0, meas, sizeof meas);
      memcpy(tau, lp->cmd, sizeof tau);
      saturate(lp->tr, tau, sat);
      if (stage_tau) memcpy(stage_tau[st], tau, sizeof tau);
      if (stage_sat) memcpy(stage_sat[st], sat, sizeof sat);
    }
#if TRUTH_XC
    for (i = 0; i < lp->nxc; ++i) kk[st][MP_(NS) + i] = tau_held ? (P_(real))0 : lp->xc_dot[i];
#endif
    rc = plant_of(xs, tau, lp->tr->p_truth, vc, vd, kk[st]);
    if (rc || !all_finite_(kk[st], MP_(NS))) return MP_(ERR_NONFINITE_RESULT);
  }
#if TRUTH_XC
  for (i = 0; i < lp->nx; ++i)
    out[i] = (P_(real))(x[i] + h / 6 * (kk[0][i] + 2 * kk[1][i] + 2 * kk[2][i] + kk[3][i]));
  for (; i < MP_(NX_MAX); ++i) out[i] = 0;
  return all_finite_(out, lp->nx) ? MP_(OK) : MP_(ERR_NONFINITE_RESULT);
#else
  for (i = 0; i < MP_(NS); ++i)
    out[i] = (P_(real))(x[i] + h / 6 * (kk[0][i] + 2 * kk[1][i] + 2 * kk[2][i] + kk[3][i]));
  return all_finite_(out, MP_(NS)) ? MP_(OK) : MP_(ERR_NONFINITE_RESULT);
#endif
}

/* 1 when the law's forces cross a saturation limit inside an RK4 step of continuous control, seen
 * as a change of the clip pattern (-1, 0, +1 per force) between its stages and its halves' (stage_tau):
 * the step-doubling estimate then measures the kink, not the step's error, and is not used. */
static int at_limit(double applied, double mx) {
  return applied >= mx ? 1 : applied <= -mx ? -1 : 0;
}

static int kinked(const P_(truth_options) *tr, P_(real) stage_tau[3][4][MP_(NTAU)]) {
  int st, i;
  for (i = 0; i < MP_(NTAU); ++i)
    for (st = 1; st < 12; ++st)
      if (at_limit((double)stage_tau[st / 4][st % 4][i], tr->tau_max[i]) !=
          at_limit((double)stage_tau[0][0][i], tr->tau_max[i])) return 1;
  return 0;
}

static double distance_(const P_(real) s[MP_(NS)]) {
  return hypot((double)s[0], (double)s[1]);
}

typedef struct {
  double *samples, *controls;
  long max_rows, n_rows, last_instant, n_instants;
  double sample_dt, dt, t_last_row;
#if TRUTH_XC
  int nx;                             /* the law's width of x: rows of (t, x), 1 + nx doubles */
#endif
} rows;

#if TRUTH_XC
static void put_row(rows *rw, double t, const P_(real) *s, const P_(real) tau[MP_(NTAU)],
                    const P_(real) meas[MP_(NS)]) {
  double *row;
  int i;
  if (!rw->samples || rw->n_rows >= rw->max_rows) return;   /* never full: max_rows >= the schedule's */
  row = rw->samples + (1 + rw->nx) * rw->n_rows;
  row[0] = t;
  for (i = 0; i < rw->nx; ++i) row[1 + i] = (double)s[i];
#else
static void put_row(rows *rw, double t, const P_(real) s[MP_(NS)], const P_(real) tau[MP_(NTAU)],
                    const P_(real) meas[MP_(NS)]) {
  double *row;
  int i;
  if (!rw->samples || rw->n_rows >= rw->max_rows) return;   /* never full: max_rows >= the schedule's */
  row = rw->samples + MP_(ROW) * rw->n_rows;
  row[0] = t;
  for (i = 0; i < MP_(NS); ++i) row[1 + i] = (double)s[i];
#endif
  if (rw->controls) {
    row = rw->controls + MP_(TRUTH_CROW) * rw->n_rows;
    row[0] = t;
    for (i = 0; i < MP_(NTAU); ++i) row[1 + i] = (double)tau[i];
    for (i = 0; i < MP_(NS); ++i) row[1 + MP_(NTAU) + i] = (double)meas[i];
  }
  ++rw->n_rows;
  rw->t_last_row = t;
}

static long instant_of(const rows *rw, double t) {
  double q = floor(t / rw->sample_dt + SAMPLE_TOL * (rw->dt / rw->sample_dt));
  if (!(q >= 0)) return 0;
  if (!(q <= (double)rw->n_instants)) return rw->n_instants;
  return (long)q;
}

/* |phi| = |wrap(psi - theta)| of s, in [0, pi]: with to_polar, its phi (the kernels' branch-free
 * half-open atan2 of psi - theta's sine and cosine: one source for the wrap, exact for any heading);
 * without, the kernels' branch-free half-open atan2 (derivations/to_casadi.py's atan2_half_open) of
 * psi - theta's sine and cosine, exact for any heading; NaN where e overflows. */
static double abs_phi_of(const P_(real) s[MP_(NS)]) {
#if TRUTH_TO_POLAR
  P_(real) pol[3];
  return P_(to_polar)(s, pol) ? NAN : fabs((double)pol[2]);
#else
  double x = s[0], y = s[1], c = -(x * cos((double)s[2]) + y * sin((double)s[2])), sn = y * cos((double)s[2]) - x * sin((double)s[2]);
  double a = atan2(sn, c), d = a + PI_;
  return isfinite(a) ? fabs(a + 2 * PI_ * (1 - d / (d + HALF_OPEN_TINY))) : NAN;
#endif
}

/* Station keeping (hold_radius > 0): the run goes on after the arrival at t_a, e_end the true e at
 * the end of the step it happened in; the worst excursion starts at e_stop (e at t_a), or at e itself
 * for a start inside e_stop. The final hold starts there too (t_settled), until e leaves the radius. */
static void hold_start(P_(truth_metrics) *m, double t_a, double e_stop, double e_end) {
  m->e_hold_max = t_a > 0 ? fmax(e_stop, e_end) : e_end;
  m->t_settled = t_a;
}

/* The instant the true e crossed `level` in the RK4 step from t - h (e = e_prev) to t (e), linear
 * in the step: the arrival (falling through e_stop) and the exit (rising through the hold radius). */
static double linear_crossing(double t, double h, double e_prev, double e, double level) {
  return t - h + h * (e_prev - level) / (e_prev - e);
}

/* After the arrival, a step from t - h (true e = e_prev) to t (e): the worst excursion at its end,
 * the first time e rose above the hold radius, and the final hold: lost when e is above the radius,
 * started again when e falls below e_stop (a vehicle that flew through the target at speed and came
 * back). The RK4 loop's, at the step ends. */
static void hold_step_linear(P_(truth_metrics) *m, double radius, double e_stop, double t, double h, double e_prev,
                             double e) {
  if (e > m->e_hold_max) m->e_hold_max = e;
  if (e > radius) {
    if (isnan(m->t_left)) m->t_left = e_prev > radius ? t - h : linear_crossing(t, h, e_prev, e, radius);
    m->t_settled = NAN;
  } else if (isnan(m->t_settled) && e < e_stop) {
    m->t_settled = e_prev < e_stop ? t - h : linear_crossing(t, h, e_prev, e, e_stop);
  }
}

/* The metrics and the result at the run's end, at state x and time t after `steps` steps (the RK4
 * loop's and the adaptive one's: the latter adds its own fields to res). */
static void end_run(const loop *lp, const P_(real) *x, int status, int arrived, int stiff, double t, long steps,
                    double worst, const rows *rw, P_(truth_metrics) *m, P_(sim_result) *res) {
  int i;
  m->status = status;
  m->arrived = arrived;
  m->t_end = t;
  m->e_end = distance_(x);
  m->abs_phi_end = abs_phi_of(x);
  for (i = 0; i < MP_(NS) - 3; ++i) m->abs_nu_end[i] = fabs((double)x[3 + i]);
  m->stiff_fired = stiff;
  m->error_estimate = worst;
  m->n_steps = steps;
  m->n_updates = lp->n_updates;
  m->n_held = lp->n_held;
  if (res) {
    memset(res, 0, sizeof *res);
    res->status = status;
    res->arrived = arrived;
    res->t_end = t;
    res->e_end = m->e_end;
    res->n_steps = steps;
    res->n_samples = rw->n_rows;
    res->error_estimate = worst;
    res->finished = 1;
  }
}

/* The run with an explicit pair (runtime/truth_adaptive.c, later in this file). */
static void run_truth_adaptive(int law, const P_(real) *s0, const P_(real) *p, const P_(real) *k,
                               const P_(real) *in, const P_(truth_options) *tr, const P_(sim_options) *opt,
                               rows *rw, P_(sim_result) *res, P_(truth_metrics) *m);

/* The run with RK4 at dt, on checked arguments. */
#if TRUTH_XC
/* s, next, half and two hold x = (s, x_c); the step-doubling watch and e look at s alone. */
static void run_truth(int law, const P_(real) *s0, const P_(real) *p, const P_(real) *k,
                      const P_(real) *in, const P_(truth_options) *tr, const P_(sim_options) *opt,
                      rows *rw, P_(sim_result) *res, P_(truth_metrics) *m) {
  P_(schedule) sched;
  loop lp;
  P_(real) s[MP_(NX_MAX)], next[MP_(NX_MAX)], half[MP_(NX_MAX)], two[MP_(NX_MAX)], meas[MP_(NS)], meas_prev[MP_(NS)];
  P_(real) xc_next[MP_(NX_MAX) - MP_(NS)];
  int update = 0;     /* this step starts with a controller update: x_c,k+1 = xc_next after it */
#else
static void run_truth(int law, const P_(real) s0[MP_(NS)], const P_(real) *p, const P_(real) *k,
                      const P_(real) *in, const P_(truth_options) *tr, const P_(sim_options) *opt,
                      rows *rw, P_(sim_result) *res, P_(truth_metrics) *m) {
  P_(schedule) sched;
  loop lp;
  P_(real) s[MP_(NS)], next[MP_(NS)], half[MP_(NS)], two[MP_(NS)], meas[MP_(NS)], meas_prev[MP_(NS)];
#endif
  P_(real) applied[MP_(NTAU)], pending[MP_(NTAU)], prev[MP_(NTAU)], stage_tau[4][MP_(NTAU)];
  int stage_sat[4][MP_(NTAU)], sat[MP_(NTAU)], i, st, status = MP_(OK), arrived = 0, stiff = 0, first = 1;
  int pending_step = 0;   /* applied and meas hold a step that is not accepted (yet) */
  const int hold = tr->hold_radius > 0;   /* station keeping: the run goes on after the arrival */
  double b[2], b1[2], vc0[2], vcd[2], vmid[2], h, t = 0, e, e_prev = 0, e_step, err, worst = 0, dt_needed = 0;
  long n = 0, j;
  P_(schedule_of)(opt, &sched);
  memset(&lp, 0, sizeof lp);
  lp.law = law; lp.p = p; lp.k = k; lp.in = in; lp.tr = tr;
  lp.n_c = period_steps(tr, opt);
  memset(m, 0, sizeof *m);
  m->t_arrival = NAN;
  m->t_left = NAN;
  m->e_hold_max = NAN;
  m->t_settled = NAN;
#if TRUTH_XC
  lp.nx = NX_[law];
  lp.nxc = NXC_[law];
  memset(s, 0, sizeof s);
  memcpy(s, s0, sizeof s[0] * (size_t)lp.nx);
#else
  memcpy(s, s0, sizeof s);
#endif
  memset(applied, 0, sizeof applied);
  memset(pending, 0, sizeof pending);
  memset(sat, 0, sizeof sat);
  memcpy(meas, s0, sizeof meas);
  current_start(tr, b);
  e = distance_(s);
  m->e_min = e;
  rw->n_rows = 0;
  rw->last_instant = 0;
  put_row(rw, 0.0, s, applied, meas);   /* its control part is rewritten by the first step */
  if (e < opt->e_stop) {
    arrived = 1;
    m->t_arrival = 0;
    if (hold) hold_start(m, 0, opt->e_stop, e);
  }
  /* bounded by the schedule's integer step count */
  while (!(arrived && !hold) && n < sched.n_steps) {
    if (opt->max_steps > 0 && n >= opt->max_steps) { status = MP_(ERR_MAX_STEPS_RUN); break; }   /* as P_(simulate) */
    h = n < sched.n_full ? opt->dt : opt->t_final - (double)sched.n_full * opt->dt;
    current_next(tr, n + 1, h, b, b1);
    vc0[0] = tr->vc_x + b[0];
    vc0[1] = tr->vc_y + b[1];
    vcd[0] = (b1[0] - b[0]) / h;
    vcd[1] = (b1[1] - b[1]) / h;
    memcpy(prev, applied, sizeof prev);
    memcpy(meas_prev, meas, sizeof meas_prev);
    pending_step = 1;
#if TRUTH_XC
    update = 0;
#endif
    if (lp.n_c > 0 && n % lp.n_c == 0) {   /* a controller update: measure, command, delay, limit, hold */
#if TRUTH_XC
      if (control_update(&lp, opt, n / lp.n_c, s, meas, applied, pending, prev, sat, m, &first, xc_next)) {
        status = MP_(ERR_NONFINITE_RESULT);
        break;
      }
      update = 1;
#else
      if (control_update(&lp, opt, n / lp.n_c, s, meas, applied, pending, prev, sat, m, &first, NULL)) {
        status = MP_(ERR_NONFINITE_RESULT);
        break;
      }
#endif
    } else if (lp.n_c == 0) {
      noise_of(tr, n, lp.noise);
    }
    st = rk4(&lp, s, h, vc0, vcd, lp.n_c > 0 ? applied : NULL, stage_tau, stage_sat, meas, next);
    if (st) { status = st; break; }
#if TRUTH_XC
    if (update) memcpy(next + MP_(NS), xc_next, sizeof xc_next[0] * (size_t)lp.nxc);
#endif
    e_step = 0;
    if (lp.n_c == 0) {     /* the law in every stage: Simpson's weights of RK4 for the energy */
      for (i = 0; i < MP_(NTAU); ++i) {
        applied[i] = stage_tau[0][i];
        sat[i] = stage_sat[0][i];
        /* in double in both builds: a float's square overflows at |tau| ~ 1.8e19 */
        e_step += h / 6 * ((double)stage_tau[0][i] * (double)stage_tau[0][i] +
                           2 * ((double)stage_tau[1][i] * (double)stage_tau[1][i]) +
                           2 * ((double)stage_tau[2][i] * (double)stage_tau[2][i]) +
                           (double)stage_tau[3][i] * (double)stage_tau[3][i]);
        if (!first) m->tv[i] += fabs((double)applied[i] - (double)prev[i]);
        for (st = 0; st < 4; ++st)
          if (fabs((double)stage_tau[st][i]) > m->peak[i]) m->peak[i] = fabs((double)stage_tau[st][i]);
      }
      first = 0;
    } else {
      for (i = 0; i < MP_(NTAU); ++i) e_step += h * (double)applied[i] * (double)applied[i];
    }
    if (n == 0) { rw->n_rows = 0; put_row(rw, 0.0, s, applied, meas); }
    if (opt->check_every > 0 && n % opt->check_every == 0) {
      /* the check's own law evaluations are neither updates nor the last command */
      long kept_held = lp.n_held, kept_updates = lp.n_updates;
      P_(real) kept_cmd[MP_(NTAU)];
      /* continuous control: the 4 stages of the step and the 8 of its halves, whose clip patterns
       * show a saturation switch inside the step (kinked) */
      P_(real) check_tau[3][4][MP_(NTAU)];
      int check_sat[2][4][MP_(NTAU)];
      memcpy(kept_cmd, lp.cmd, sizeof kept_cmd);
      vmid[0] = vc0[0] + vcd[0] * h / 2;
      vmid[1] = vc0[1] + vcd[1] * h / 2;
      memcpy(check_tau[0], stage_tau, sizeof stage_tau);
      err = INFINITY;
      if (!rk4(&lp, s, h / 2, vc0, vcd, lp.n_c > 0 ? applied : NULL, check_tau[1],
               check_sat[0], NULL, half) &&
          !rk4(&lp, half, h / 2, vmid, vcd, lp.n_c > 0 ? applied : NULL, check_tau[2],
               check_sat[1], NULL, two))
        err = P_(doubling_norm)(next, two, opt->check_rtol);
      lp.n_held = kept_held;
      lp.n_updates = kept_updates;
      memcpy(lp.cmd, kept_cmd, sizeof kept_cmd);
      /* a kink inside the step: its estimate is not the step's error, and the step is accepted as it is */
      if (lp.n_c == 0 && isfinite(err) && kinked(tr, check_tau)) err = 0;
      if (!(err <= worst)) worst = err;
      if (!(err <= 1.0)) {
        status = MP_(ERR_STIFF);
        stiff = 1;
        dt_needed = isfinite(err) ? 0.9 * h * pow(err, -0.2) : h / 10;
        break;
      }
    }
    /* finite forces whose squares (or changes) overflow: the metrics would be infinite, so the step
     * is not accepted and the run ends */
    if (!isfinite(m->energy + e_step)) { status = MP_(ERR_NONFINITE_RESULT); break; }
    for (i = 0; i < MP_(NTAU) && isfinite(m->tv[i]); ++i) {}
    if (i < MP_(NTAU)) { status = MP_(ERR_NONFINITE_RESULT); break; }
    m->energy += e_step;     /* the step is accepted: its energy and saturation count */
    for (i = 0; i < MP_(NTAU); ++i)
      if (sat[i]) m->sat_time[i] += h;
    memcpy(s, next, sizeof s);
    pending_step = 0;
    b[0] = b1[0];
    b[1] = b1[1];
    ++n;
    t = n <= sched.n_full ? (double)n * opt->dt : opt->t_final;
    e_prev = e;
    e = distance_(s);
    if (!isfinite(e)) { status = MP_(ERR_NONFINITE_RESULT); break; }
    if (e < m->e_min) m->e_min = e;
    j = instant_of(rw, t);
    if (j > rw->last_instant) {       /* each row raises j, and j <= n_instants */
      put_row(rw, t, s, applied, meas);
      rw->last_instant = j;
    }
    if (arrived) hold_step_linear(m, tr->hold_radius, opt->e_stop, t, h, e_prev, e);
    else if (e < opt->e_stop) {   /* linear in the step between the last two true distances */
      arrived = 1;
      m->t_arrival = linear_crossing(t, h, e_prev, e, opt->e_stop);
      if (hold) hold_start(m, m->t_arrival, opt->e_stop, e);
    }
  }
  if (pending_step) {     /* the last row's tau and measured state are those of the last accepted step */
    memcpy(applied, prev, sizeof applied);
    memcpy(meas, meas_prev, sizeof meas);
  }
  if (rw->n_rows > 0 && rw->t_last_row != t) put_row(rw, t, s, applied, meas);
  end_run(&lp, s, status, arrived, stiff, t, n, worst, rw, m, res);
  if (res) res->dt_needed = dt_needed;
}

#if TRUTH_XC
int P_(truth_simulate)(int law, const P_(real) *s0, const P_(real) p_nominal[MP_(NP)],
#else
int P_(truth_simulate)(int law, const P_(real) s0[MP_(NS)], const P_(real) p_nominal[MP_(NP)],
#endif
    const P_(real) *k, const P_(real) *in, const P_(truth_options) *truth, const P_(sim_options) *opt,
    double *samples, long max_samples, double *controls, P_(sim_result) *res, P_(truth_metrics) *metrics) {
  P_(schedule) sched;
  P_(truth_options) tr;
  P_(sim_result) r;
  P_(truth_metrics) m;
  rows rw;
  int rc;
  if (!samples || !res || !metrics) return MP_(ERR_ARG);
  rc = P_(truth_check)(law, s0, p_nominal, k, in, truth, opt);
  if (rc) return rc;
  P_(schedule_of)(opt, &sched);
  if (max_samples < sched.max_rows) return MP_(ERR_ARG);
  tr = *truth;     /* a copy: the run never reads the caller's struct again */
  memset(&rw, 0, sizeof rw);
  rw.samples = samples;
  rw.controls = controls;
  rw.max_rows = max_samples;
  rw.n_instants = sched.n_instants;
  rw.sample_dt = opt->sample_dt;
  rw.dt = opt->dt;
#if TRUTH_XC
  rw.nx = NX_[law];
#endif
  (opt->method == MP_(METHOD_RK4) ? run_truth : run_truth_adaptive)(law, s0, p_nominal, k, in, &tr, opt, &rw, &r, &m);
  *res = r;
  *metrics = m;
  return r.status;
}

int P_(truth_batch)(int law, long n, const P_(real) *s0, const P_(real) p_nominal[MP_(NP)],
    const P_(real) *k, const P_(real) *in, const P_(truth_options) *truth, const P_(sim_options) *opt,
    P_(truth_metrics) *metrics_out) {
  P_(truth_metrics) m;
  rows rw;
  long i;
  int rc;
#if TRUTH_XC
  long nx = law >= 0 && law < MP_(NLAWS) ? NX_[law] : MP_(NS);   /* s0: n rows of the law's x */
  if (n < 0 || (n > 0 && (!s0 || !truth || !metrics_out))) return MP_(ERR_ARG);
  for (i = 0; i < n; ++i) {   /* every trajectory is checked before any is run */
    rc = P_(truth_check)(law, s0 + nx * i, p_nominal, k, in, truth + i, opt);
#else
  if (n < 0 || (n > 0 && (!s0 || !truth || !metrics_out))) return MP_(ERR_ARG);
  for (i = 0; i < n; ++i) {   /* every trajectory is checked before any is run */
    rc = P_(truth_check)(law, s0 + MP_(NS) * i, p_nominal, k, in, truth + i, opt);
#endif
    if (rc) return rc;
  }
  for (i = 0; i < n; ++i) {
    memset(&rw, 0, sizeof rw);     /* no samples */
    rw.sample_dt = opt->sample_dt;
    rw.dt = opt->dt;
#if TRUTH_XC
    (opt->method == MP_(METHOD_RK4) ? run_truth : run_truth_adaptive)(law, s0 + nx * i, p_nominal, k, in, truth + i, opt,
                                                                       &rw, NULL, &m);
#else
    (opt->method == MP_(METHOD_RK4) ? run_truth : run_truth_adaptive)(law, s0 + MP_(NS) * i, p_nominal, k, in, truth + i, opt,
                                                                       &rw, NULL, &m);
#endif
    metrics_out[i] = m;
  }
  return MP_(OK);
}

int P_(truth_noise)(const P_(truth_options) *truth, long j, double noise[MP_(NS)]) {
  double out[MP_(NS)];
  int i;
  if (!truth || !noise || j < 0) return MP_(ERR_ARG);
  for (i = 0; i < MP_(NS); ++i)
    if (!(isfinite(truth->noise_sigma[i]) && truth->noise_sigma[i] >= 0)) return MP_(ERR_NOISE_SIGMA);
  noise_of(truth, j, out);
  for (i = 0; i < MP_(NS); ++i)     /* sigma near DBL_MAX times a draw above 1 */
    if (!isfinite(out[i])) return MP_(ERR_NONFINITE_RESULT);
  memcpy(noise, out, sizeof out);
  return MP_(OK);
}

int P_(truth_vc)(const P_(truth_options) *truth, long n, double h, double vc[2]) {
  double b[2], b1[2];
  long i;
  if (!truth || !vc || n < 0 || (double)n > MP_(MAX_STEPS)) return MP_(ERR_ARG);
  if (!(isfinite(h) && h > 0)) return MP_(ERR_STEP);
  if (!isfinite(truth->vc_x) || !isfinite(truth->vc_y)) return MP_(ERR_VC);
  if (!(isfinite(truth->gm_tau) && truth->gm_tau >= 0)) return MP_(ERR_GM_TAU);
  if (!(isfinite(truth->gm_sigma) && truth->gm_sigma >= 0) || (truth->gm_tau == 0 && truth->gm_sigma != 0))
    return MP_(ERR_GM_SIGMA);
  current_start(truth, b);
  for (i = 1; i <= n; ++i) {
    current_next(truth, i, h, b, b1);
    b[0] = b1[0];
    b[1] = b1[1];
  }
  /* gm_sigma near DBL_MAX: b overflows, and 0 * inf is NaN once exp(-h / gm_tau) underflows */
  if (!isfinite(truth->vc_x + b[0]) || !isfinite(truth->vc_y + b[1])) return MP_(ERR_NONFINITE_RESULT);
  vc[0] = truth->vc_x + b[0];
  vc[1] = truth->vc_y + b[1];
  return MP_(OK);
}

unsigned long P_(truth_options_size)(void) {
  return (unsigned long)sizeof(P_(truth_options));
}

unsigned long P_(truth_metrics_size)(void) {
  return (unsigned long)sizeof(P_(truth_metrics));
}
