/* The truth plant with the ideal plant's explicit pairs (DOPRI5, DOP853, AUTO), copied as it is after
 * runtime/truth.c into <stem>_truth.c (it uses that part's loop, command, control_update, generator,
 * rows and checks; its tableaus come from the template head, derivations/c/tableaus.py).
 *
 * The run is cut into segments at the breaks of the dt grid where something the right-hand side
 * reads changes: the controller's instants (sampled control: the held forces), and every dt when
 * the Gauss-Markov current is on (its slope) or, with continuous control, the noise is (the
 * measurement). Noise and current are drawn on the dt grid exactly as the RK4 loop draws them, so a
 * trajectory sees the same realization whatever the method. Inside a segment the right-hand side is
 * smooth, with one exception: under continuous control a force can cross its saturation limit. That
 * kink is located as an event: within a step the clip pattern (-1, 0, +1 per force) is frozen, so
 * the error estimate never spans a kink; a stage or the step's end whose law force leaves the
 * pattern starts a scan of the step's dense output, the first crossing is bisected to
 * TA_LOCATION_TOL, the step is retaken to end there, and the pattern switches.
 *
 * The arrival is located on the dense output as the ideal runs locate it, and a dip below e_stop
 * inside a step (both ends above it) is looked for on the dense output whenever the step's ends are
 * close enough to e_stop for its speed to reach it. With a hold radius (station keeping) the run goes
 * on after the arrival, and a step that comes within reach of the radius is scanned the same way for
 * the first time e rose above it (t_left) and its worst excursion. Every loop is bounded by an integer: the
 * stages, the states, the segments (the dt grid's steps), max_steps attempts, the scans and the
 * bisections; the attempts, by max_steps or else by MP_(TRUTH_STEP_BUDGET) per simulated second (a run
 * that needs more has diverged: it ends MP_(ERR_RUNAWAY)). The truth plant has no implicit method: a run
 * that Hairer's stiffness test finds stiff goes on with the pair (stiff_fired records it). */

#if TRUTH_XC
#define TA_NX MP_(NX_MAX)
#else
#define TA_NX MP_(NS)
#endif
/* points of the dense output a step's scan for a saturation switch or a dip looks at */
#define TA_SCAN 16

/* A segment: what the right-hand side holds fixed between two breaks. */
typedef struct {
  loop *lp;
  const P_(sim_options) *opt;
  int sampled;
  const P_(real) *held;        /* sampled: the applied forces */
  int pattern[MP_(NTAU)];      /* continuous: -1 at -tau_max, +1 at +tau_max, 0 the law's own force */
  double t0, vc0[2], vcd[2];   /* V_c = vc0 + vcd (t - t0) */
  long n_rhs;
} seg;

static int width_(const loop *lp) {
#if TRUTH_XC
  return lp->nx;
#else
  (void)lp;
  return MP_(NS);
#endif
}

static int clip_of(double raw, double mx) {
  return raw > mx ? 1 : raw < -mx ? -1 : 0;
}

/* f = x_dot of the truth closed loop at (t, x) in the segment; tau receives the applied forces and
 * *left is set when (continuous control) a law force is outside the frozen pattern. */
static int ta_rhs(seg *sg, double t, const P_(real) *x, P_(real) *f, P_(real) tau[MP_(NTAU)], int *left) {
  loop *lp = sg->lp;
  P_(real) meas[MP_(NS)], vc[2], vd[2];
  int i, clipped[MP_(NTAU)];
  ++sg->n_rhs;
  if (sg->sampled) memcpy(tau, sg->held, sizeof(P_(real)) * MP_(NTAU));
  else {
    if (command(lp, x, meas)) return MP_(ERR_NONFINITE_RESULT);
    for (i = 0; i < MP_(NTAU); ++i) {
      if (clip_of((double)lp->cmd[i], lp->tr->tau_max[i]) != sg->pattern[i]) *left = 1;
      tau[i] = sg->pattern[i] > 0 ? (P_(real))lp->tr->tau_max[i]
             : sg->pattern[i] < 0 ? (P_(real))-lp->tr->tau_max[i] : lp->cmd[i];
    }
    /* a stage's state is off the path: its force may overshoot the limit before the step is cut at
     * the switch, and no actuator applies more than its limit */
    if (*left) saturate(lp->tr, tau, clipped);
  }
  vc[0] = (P_(real))(sg->vc0[0] + sg->vcd[0] * (t - sg->t0));
  vc[1] = (P_(real))(sg->vc0[1] + sg->vcd[1] * (t - sg->t0));
  vd[0] = (P_(real))sg->vcd[0];
  vd[1] = (P_(real))sg->vcd[1];
#if TRUTH_XC
  for (i = 0; i < lp->nxc; ++i) f[MP_(NS) + i] = sg->sampled ? (P_(real))0 : lp->xc_dot[i];
  for (i = lp->nx; i < MP_(NX_MAX); ++i) f[i] = 0;
#endif
  if (plant_of(x, tau, lp->tr->p_truth, vc, vd, f) || !all_finite_(f, MP_(NS))) return MP_(ERR_NONFINITE_RESULT);
  return MP_(OK);
}

/* The law at x once more, aside (continuous control): cmd receives its force (or the held one),
 * meas the measured state; the loop's updates, held count and last command are kept. */
static int command_aside(loop *lp, const P_(real) *x, P_(real) meas[MP_(NS)], P_(real) cmd[MP_(NTAU)]) {
  P_(real) kept[MP_(NTAU)];
  long kept_updates = lp->n_updates, kept_held = lp->n_held;
  int rc;
  memcpy(kept, lp->cmd, sizeof kept);
  rc = command(lp, x, meas);
  memcpy(cmd, lp->cmd, sizeof kept);
  memcpy(lp->cmd, kept, sizeof kept);
  lp->n_updates = kept_updates;
  lp->n_held = kept_held;
  return rc;
}

/* The clip pattern of the law's forces at x (continuous control). */
static int pattern_at(seg *sg, const P_(real) *x, int pattern[MP_(NTAU)]) {
  P_(real) meas[MP_(NS)], cmd[MP_(NTAU)];
  int i, rc = command_aside(sg->lp, x, meas, cmd);
  for (i = 0; i < MP_(NTAU) && !rc; ++i) pattern[i] = clip_of((double)cmd[i], sg->lp->tr->tau_max[i]);
  return rc;
}

/* sum_i (v_i / sc_i)^2 over the states */
static double sq_over(const double v[TA_NX], const double sc[TA_NX]) {
  double sum = 0, q;
  int i;
  for (i = 0; i < TA_NX; ++i) {
    q = v[i] / sc[i];
    sum += q * q;
  }
  return sum;
}

/* the pair's tableau: its 16 x 16 a (row ns: b) and its nodes c */
static const double (*a_of(int dp8))[16] { return dp8 ? TA_DP8_A : TA_DP5_A; }
static const double *c_of(int dp8) { return dp8 ? TA_DP8_C : TA_DP5_C; }

/* One step of the pair from (t, x) of length h, k[0] = f(x) given: k holds the stages and, after
 * the last, f(x_new); st_tau the applied forces of each (row 0 given). Returns the error norm
 * (INFINITY when a value is not finite) and Hairer's estimate h |lambda| from the stage at c = 1. */
static double ta_step(seg *sg, int dp8, double t, double h, const P_(real) *x, P_(real) k[16][TA_NX],
                      P_(real) st_tau[16][MP_(NTAU)], P_(real) x_new[TA_NX], double *h_lambda, int *left) {
  const int ns = dp8 ? TA_DP8_STAGES : TA_DP5_STAGES, w = width_(sg->lp);
  const double (*A)[16] = a_of(dp8), *C = c_of(dp8);
  P_(real) y[TA_NX];
  double acc, v5[TA_NX], v3[TA_NX], sc[TA_NX], num = 0, den = 0, d, n5, n3;
  int i, j, c;
  memset(y, 0, sizeof y);
  memset(x_new, 0, sizeof(P_(real)) * TA_NX);
  for (i = 1; i < ns; ++i) {
    for (c = 0; c < w; ++c) {
      acc = 0;
      for (j = 0; j < i; ++j) acc += A[i][j] * (double)k[j][c];
      y[c] = (P_(real))((double)x[c] + h * acc);
    }
    if (ta_rhs(sg, t + C[i] * h, y, k[i], st_tau[i], left)) return INFINITY;
  }
  for (c = 0; c < w; ++c) {
    acc = 0;
    for (j = 0; j < ns; ++j) acc += A[ns][j] * (double)k[j][c];
    x_new[c] = (P_(real))((double)x[c] + h * acc);
  }
  if (!all_finite_(x_new, w) || ta_rhs(sg, t + h, x_new, k[ns], st_tau[ns], left)) return INFINITY;
  for (c = 0; c < w; ++c) {
    d = (double)k[ns][c] - (double)k[ns - 1][c];
    num += d * d;
    d = (double)x_new[c] - (double)y[c];
    den += d * d;
  }
  *h_lambda = den > 0 ? h * sqrt(num / den) : 0;
  memset(v5, 0, sizeof v5);
  memset(v3, 0, sizeof v3);
  for (c = 0; c < w; ++c)
    for (j = 0; j <= ns; ++j) {
      if (dp8) {
        v5[c] += TA_DP8_E5[j] * (double)k[j][c];
        v3[c] += TA_DP8_E3[j] * (double)k[j][c];
      } else v5[c] += h * TA_DP5_E[j] * (double)k[j][c];
    }
  P_(i_error_weights)(sg->opt, x, x_new, sc);
  n5 = sq_over(v5, sc);
  if (!dp8) d = sqrt(n5 / TA_NX);
  else {
    n3 = sq_over(v3, sc);
    d = n5 == 0 && n3 == 0 ? 0 : fabs(h) * n5 / sqrt((n5 + 0.01 * n3) * TA_NX);
  }
  return isfinite(d) ? d : INFINITY;
}

/* The dense output of the step from x to x_new (stages k): its terms, as the ideal plant's; DOP853's
 * costs 3 more evaluations, and the cubic Hermite stands in if one is not finite. Returns the count. */
static int ta_dense(seg *sg, int dp8, double t, double h, const P_(real) *x, const P_(real) *x_new,
                    P_(real) k[16][TA_NX], P_(real) dense[8][TA_NX]) {
  const int ns = dp8 ? TA_DP8_STAGES : TA_DP5_STAGES;
  P_(real) y[TA_NX], scratch[MP_(NTAU)];
  double acc;
  int c, i, j, m = dp8 ? 7 : 4, ignored = 0;
  memset(y, 0, sizeof y);
  P_(i_hermite)(x, k[0], x_new, k[ns], h, dense);
  if (!dp8) {
    for (c = 0; c < TA_NX; ++c) {
      acc = 0;
      for (j = 0; j <= ns; ++j) acc += TA_DP5_D[j] * (double)k[j][c];
      dense[4][c] = (P_(real))(h * acc);
    }
    return m;
  }
  for (i = ns + 1; i < 16 && m == 7; ++i) {
    for (c = 0; c < width_(sg->lp); ++c) {
      acc = 0;
      for (j = 0; j < i; ++j) acc += TA_DP8_A[i][j] * (double)k[j][c];
      y[c] = (P_(real))((double)x[c] + h * acc);
    }
    if (ta_rhs(sg, t + TA_DP8_C[i] * h, y, k[i], scratch, &ignored)) m = 3;
  }
  for (i = 0; i < 4 && m == 7; ++i)
    for (c = 0; c < TA_NX; ++c) {
      acc = 0;
      for (j = 0; j < 16; ++j) acc += TA_DP8_D[i][j] * (double)k[j][c];
      dense[4 + i][c] = (P_(real))(h * acc);
    }
  return m;
}

/* The first theta in (0, 1] of the step where the law's forces leave the frozen pattern, on the
 * dense output: a scan of TA_SCAN points, then bisection of the first bracket to TA_LOCATION_TOL.
 * Returns 0 when the scan finds none (a stage's excursion the path does not make), else 1 with the
 * bracket [lo, hi] (hi: outside the pattern) and hi's pattern in next. */
static int switch_in(seg *sg, P_(real) dense[8][TA_NX], int m, double h, double *lo, double *hi,
                     int next[MP_(NTAU)]) {
  P_(real) y[TA_NX];
  int pat[MP_(NTAU)], i, it, found = 0, same;
  double a = 0, b = 1, mid;
  for (i = 1; i <= TA_SCAN && !found; ++i) {
    P_(i_dense_at)(dense, m, (double)i / TA_SCAN, y);
    if (pattern_at(sg, y, pat)) return 0;
    same = !memcmp(pat, sg->pattern, sizeof pat);
    if (!same) { found = 1; b = (double)i / TA_SCAN; memcpy(next, pat, sizeof pat); }
    else a = (double)i / TA_SCAN;
  }
  if (!found) return 0;
  for (it = 0; it < TA_LOCATION_ITERATIONS && (b - a) * h > TA_LOCATION_TOL; ++it) {
    mid = 0.5 * (a + b);
    P_(i_dense_at)(dense, m, mid, y);
    if (pattern_at(sg, y, pat)) break;
    if (memcmp(pat, sg->pattern, sizeof pat)) { b = mid; memcpy(next, pat, sizeof pat); }
    else a = mid;
  }
  *lo = a;
  *hi = b;
  return 1;
}

/* 1 when e can change by `gap` inside the step (a dip from the nearer end to e_stop, a rise to the
 * hold radius): the ground speed |R nu| is |(u, v)| (plus the water's, for a kinematic-current
 * model), so e changes by at most the speed times the step; twice the ends' speeds leave room for
 * its change inside the step. */
static int within_reach(const seg *sg, double h, const P_(real) *x, const P_(real) *x_new, double gap) {
  double drift = hypot(sg->vc0[0], sg->vc0[1]) + hypot(sg->vcd[0], sg->vcd[1]) * (sg->opt->t_final - sg->t0);
  double speed = hypot((double)x[3], (double)x[4]) + hypot((double)x_new[3], (double)x_new[4]) + 2 * drift;
  return gap <= h * speed;
}

/* Station keeping, after the arrival (at theta0 of the step, 0 for a step that starts after it): the
 * part [theta0, 1] of the step from t0 to t0 + h on its dense output, e_end at its end. A scan of
 * TA_SCAN points finds the largest e, refined by golden-section search between the scan's
 * neighbours (the worst excursion), and the first point above the radius, whose bracket is bisected
 * for the instant e left it (t_left, once); both to TA_LOCATION_TOL. hold_scan returns the largest e
 * it saw in the part. */
static double e_on(P_(real) dense[8][TA_NX], int m, double theta) {
  P_(real) y[TA_NX];
  P_(i_dense_at)(dense, m, theta, y);
  return distance_(y);
}

static double hold_scan(P_(real) dense[8][TA_NX], int m, double theta0, double t0, double h, double e_end,
                        double radius, P_(truth_metrics) *mt) {
  const double g = 0.3819660112501051;     /* the golden section, 2 - phi */
  double a = theta0, b = 1, th[TA_SCAN + 1], e[TA_SCAN + 1], lo, hi, c, d, ec, ed, mid, top_e;
  int i, it, top = 0, out = -1;
  for (i = 0; i <= TA_SCAN; ++i) {
    th[i] = theta0 + (1 - theta0) * (double)i / TA_SCAN;
    e[i] = i == TA_SCAN ? e_end : e_on(dense, m, th[i]);
    if (e[i] > e[top]) top = i;
    if (out < 0 && i > 0 && e[i] > radius) out = i;
  }
  top_e = e[top];
  if (top_e > mt->e_hold_max) mt->e_hold_max = top_e;
  if (top > 0 && top < TA_SCAN) {     /* an interior maximum: golden section on [th[top-1], th[top+1]] */
    lo = th[top - 1];
    hi = th[top + 1];
    c = hi - g * (hi - lo);
    d = lo + g * (hi - lo);
    ec = e_on(dense, m, c);
    ed = e_on(dense, m, d);
    for (it = 0; it < TA_LOCATION_ITERATIONS && (hi - lo) * h > TA_LOCATION_TOL; ++it) {
      if (ec > ed) { lo = d; d = c; ed = ec; c = hi - g * (hi - lo); ec = e_on(dense, m, c); }
      else { hi = c; c = d; ec = ed; d = lo + g * (hi - lo); ed = e_on(dense, m, d); }
    }
    top_e = fmax(top_e, fmax(ec, ed));
    if (top_e > mt->e_hold_max) mt->e_hold_max = top_e;
  }
  if (out < 0 || !isnan(mt->t_left)) return top_e;
  a = th[out - 1];
  b = th[out];
  for (it = 0; it < TA_LOCATION_ITERATIONS && (b - a) * h > TA_LOCATION_TOL; ++it) {
    mid = 0.5 * (a + b);
    if (e_on(dense, m, mid) > radius) b = mid;
    else a = mid;
  }
  mt->t_left = t0 + b * h;
  return top_e;
}

/* A dip below e_stop inside the step whose ends are above it, on the dense output (looked for when
 * within_reach of e_stop). Returns 1 with the bracket [lo, hi] of the first such point; *e_low, the smaller end's
 * e on entry, receives the smallest e the scan saw. */
static int dip_in(P_(real) dense[8][TA_NX], int m, double e_stop, double *lo, double *hi, double *e_low) {
  P_(real) y[TA_NX];
  double e, prev = 0;
  int i;
  for (i = 1; i < TA_SCAN; ++i) {
    P_(i_dense_at)(dense, m, (double)i / TA_SCAN, y);
    e = distance_(y);
    if (e < *e_low) *e_low = e;
    if (e < e_stop) { *lo = prev; *hi = (double)i / TA_SCAN; return 1; }
    prev = (double)i / TA_SCAN;
  }
  return 0;
}

/* A step from t_old to t_old + hh = t (e at its end) whose e rose above the hold radius: the final
 * hold is lost, and starts again at the step's last fall through e_stop when it ends below e_stop
 * (dense then holds the step's dense output). That fall's bracket: the last of TA_SCAN points,
 * scanned back from the end, where e >= e_stop; when none is (the rise passed between them), the
 * step's end, which is late by less than the step. */
static void hold_lost(P_(truth_metrics) *m, P_(real) dense[8][TA_NX], int mm, double t_old, double hh, double t,
                      double e, double e_stop) {
  P_(real) y[TA_NX];
  double a = -1;
  int i;
  m->t_settled = NAN;
  if (!(e < e_stop)) return;
  for (i = TA_SCAN - 1; i >= 1 && a < 0; --i) {
    P_(i_dense_at)(dense, mm, (double)i / TA_SCAN, y);
    if (distance_(y) >= e_stop) a = (double)i / TA_SCAN;
  }
  m->t_settled = a < 0 ? t : P_(i_locate_in)(dense, mm, t_old, hh, a, fmin(a + 1.0 / TA_SCAN, 1.0), e_stop);
}

/* The energy of a step, h sum_i b_i |tau_i|^2 over its stages' applied forces (the pair's own
 * quadrature of the integral, as if it were a state), in double. */
static double step_energy(int dp8, double h, P_(real) st_tau[16][MP_(NTAU)]) {
  const int ns = dp8 ? TA_DP8_STAGES : TA_DP5_STAGES;
  const double *b = a_of(dp8)[ns];
  double sum = 0, q;
  int i, j;
  for (j = 0; j < ns; ++j)
    for (i = 0; i < MP_(NTAU); ++i) {
      q = (double)st_tau[j][i];
      sum += b[j] * (q * q);
    }
  return h * sum;
}

/* Hairer's initial step (the adaptive C's i_hinit) from f(x) = f0: one more evaluation. */
static double ta_initial_step(seg *sg, int order, double t, const P_(real) *x, const P_(real) *f0, double hmax) {
  P_(real) y1[TA_NX], f1[TA_NX], scratch[MP_(NTAU)];
  int ignored = 0;
  double h = P_(i_hinit_trial)(sg->opt, x, f0, hmax, y1);
  return P_(i_hinit)(sg->opt, x, f0, ta_rhs(sg, t + h, y1, f1, scratch, &ignored) ? NULL : f1, h, order, hmax);
}

/* The applied forces and measured state at x for a row (continuous control): the law aside, clipped. */
static void row_forces(seg *sg, const P_(real) *x, P_(real) tau[MP_(NTAU)], P_(real) meas[MP_(NS)]) {
  int sat[MP_(NTAU)];
  if (command_aside(sg->lp, x, meas, tau)) memset(meas, 0, sizeof(P_(real)) * MP_(NS));
  saturate(sg->lp->tr, tau, sat);
}

/* The run, on checked arguments, with opt->method one of the explicit pairs or AUTO. */
static void run_truth_adaptive(int law, const P_(real) *s0, const P_(real) *p, const P_(real) *k,
                               const P_(real) *in, const P_(truth_options) *tr, const P_(sim_options) *opt,
                               rows *rw, P_(sim_result) *res, P_(truth_metrics) *m) {
  P_(sim_options) grid_opt = *opt;
  P_(schedule) grid;
  loop lp;
  seg sg;
  P_(real) x[TA_NX], x_new[TA_NX], x_old[TA_NX], kk[16][TA_NX], st_tau[16][MP_(NTAU)], dense[8][TA_NX];
  P_(real) applied[MP_(NTAU)], pending[MP_(NTAU)], prev[MP_(NTAU)], meas[MP_(NS)], y[TA_NX];
  P_(real) row_tau[MP_(NTAU)], row_meas[MP_(NS)], x_start[TA_NX], meas_kept[MP_(NS)];
#if TRUTH_XC
  P_(real) xc_next[MP_(NX_MAX) - MP_(NS)];
#endif
  int sat[MP_(NTAU)], next_pattern[MP_(NTAU)], i, mm = 0, dp8, ns, left, switched, status = MP_(OK), arrived = 0;
  int stiff = 0, first = 1, dense_ok, noise_on = 0, gm_on, gridded, last, stiff_hits = 0, calm_hits = 0, order;
  int rejected = 0, dipped;
  const int hold = tr->hold_radius > 0;   /* station keeping: the run goes on after the arrival */
  double b[2], b1[2], t = 0, t_old, t_end_seg, h = opt->h0, hh, err, err_old = TA_ERR_OLD_MIN, fac, alpha;
  double h_lambda, lo, hi, e, e_old, e_low, t_a, tj, h_n, unused_hl;
  /* max_steps, else the budget per simulated second (t_final <= MAX_STEPS dt, so it fits a long) */
  const double budget = fmin(ceil(MP_(TRUTH_STEP_BUDGET) * fmax(opt->t_final, 1.0)), MP_(MAX_STEPS));
  const long limit = opt->max_steps > 0 ? opt->max_steps : (long)budget;
  const int out_of_attempts = opt->max_steps > 0 ? MP_(ERR_MAX_STEPS_RUN) : MP_(ERR_RUNAWAY);
  long n = 0, n_end, stride, attempts = 0, accepted = 0, rejected_count = 0, j;
  grid_opt.method = MP_(METHOD_RK4);
  grid_opt.check_every = 0;
  P_(schedule_of)(&grid_opt, &grid);     /* checked in truth_check */
  memset(&lp, 0, sizeof lp);
  lp.law = law; lp.p = p; lp.k = k; lp.in = in; lp.tr = tr;
  lp.n_c = period_steps(tr, opt);
  memset(&sg, 0, sizeof sg);
  sg.lp = &lp;
  sg.opt = opt;
  sg.sampled = lp.n_c > 0;
  sg.held = applied;
  memset(m, 0, sizeof *m);
  m->t_arrival = NAN;
  m->t_left = NAN;
  m->e_hold_max = NAN;
  m->t_settled = NAN;
  memset(x, 0, sizeof x);
#if TRUTH_XC
  lp.nx = NX_[law];
  lp.nxc = NXC_[law];
  memcpy(x, s0, sizeof x[0] * (size_t)lp.nx);
#else
  memcpy(x, s0, sizeof x[0] * MP_(NS));
#endif
  memcpy(x_start, x, sizeof x_start);
  memset(applied, 0, sizeof applied);
  memset(pending, 0, sizeof pending);
  memset(prev, 0, sizeof prev);
  memset(sat, 0, sizeof sat);
  memcpy(meas, s0, sizeof meas);
  for (i = 0; i < MP_(NS); ++i) noise_on |= tr->noise_sigma[i] > 0;
  gm_on = tr->gm_tau > 0 && tr->gm_sigma > 0;
  gridded = gm_on || (!sg.sampled && noise_on);
  stride = gridded ? 1 : sg.sampled ? lp.n_c : grid.n_steps;
  dp8 = opt->method == MP_(METHOD_DOP853) ||
        (opt->method == MP_(METHOD_AUTO) && opt->rtol <= TA_AUTO_HIGH_ORDER_RTOL);
  ns = dp8 ? TA_DP8_STAGES : TA_DP5_STAGES;     /* k[ns], st_tau[ns]: f and the forces at the step's end */
  order = dp8 ? TA_DP8_ORDER : TA_DP5_ORDER;
  alpha = 1.0 / order - 0.75 * TA_PI_BETA;
  current_start(tr, b);
  b1[0] = b[0];
  b1[1] = b[1];
  e = distance_(x);
  m->e_min = e;
  rw->n_rows = 0;
  rw->last_instant = 0;
  put_row(rw, 0.0, x, applied, meas);   /* its control part is rewritten once the first forces are known */
  if (e < opt->e_stop) {
    arrived = 1;
    m->t_arrival = 0;
    if (hold) hold_start(m, 0, opt->e_stop, e);
  }
  /* the segments: bounded by the dt grid's integer step count */
  while (!(arrived && !hold) && status == MP_(OK) && n < grid.n_steps) {
    n_end = n + stride < grid.n_steps ? n + stride : grid.n_steps;
    t_end_seg = n_end <= grid.n_full ? (double)n_end * opt->dt : opt->t_final;
    if (gm_on) {     /* the current's slope over this dt step, drawn as the RK4 loop draws it */
      h_n = n < grid.n_full ? opt->dt : opt->t_final - (double)grid.n_full * opt->dt;
      current_next(tr, n + 1, h_n, b, b1);
      sg.vcd[0] = (b1[0] - b[0]) / h_n;
      sg.vcd[1] = (b1[1] - b[1]) / h_n;
    }
    sg.t0 = t;
    sg.vc0[0] = tr->vc_x + b[0];
    sg.vc0[1] = tr->vc_y + b[1];
    if (sg.sampled && n % lp.n_c == 0) {     /* a controller update, as the RK4 loop's */
      memcpy(prev, applied, sizeof prev);
#if TRUTH_XC
      memcpy(meas_kept, meas, sizeof meas_kept);
      if (control_update(&lp, opt, n / lp.n_c, x, meas, applied, pending, prev, sat, m, &first, xc_next)) {
        memcpy(meas, meas_kept, sizeof meas);   /* the last row: the last update's measured state */
        status = MP_(ERR_NONFINITE_RESULT);
        break;
      }
      memcpy(x + MP_(NS), xc_next, sizeof xc_next[0] * (size_t)lp.nxc);   /* x_c,k+1, held until the next */
#else
      memcpy(meas_kept, meas, sizeof meas_kept);
      if (control_update(&lp, opt, n / lp.n_c, x, meas, applied, pending, prev, sat, m, &first, NULL)) {
        memcpy(meas, meas_kept, sizeof meas);   /* the last row: the last update's measured state */
        status = MP_(ERR_NONFINITE_RESULT);
        break;
      }
#endif
    } else if (!sg.sampled) {
      if (noise_on) noise_of(tr, n, lp.noise);
      if (pattern_at(&sg, x, sg.pattern)) { status = MP_(ERR_NONFINITE_RESULT); break; }
    }
    /* the right-hand side changed at the break: f(x) afresh */
    left = 0;
    if (ta_rhs(&sg, t, x, kk[0], st_tau[0], &left)) { status = MP_(ERR_NONFINITE_RESULT); break; }
    if (!sg.sampled) {
      for (i = 0; i < MP_(NTAU); ++i) sat[i] = sg.pattern[i] != 0;
      for (i = 0; i < MP_(NS); ++i) meas[i] = (P_(real))((double)x[i] + lp.noise[i]);
      memcpy(applied, st_tau[0], sizeof applied);
    }
    if (n == 0) {     /* the start row, with the first forces (and x_c before its first update) */
      rw->n_rows = 0;
      put_row(rw, 0.0, x_start, applied, meas);
    }
    if (!(h > 0)) h = ta_initial_step(&sg, order, t, x, kk[0], t_end_seg - t);
    /* the steps of the segment: bounded by max_steps attempts in all */
    while (t < t_end_seg) {
      if (attempts >= limit) { status = out_of_attempts; break; }
      hh = h;
      last = t + 1.01 * hh >= t_end_seg;     /* never a sliver before the break */
      if (last) hh = t_end_seg - t;
      if (!(hh > 16 * DBL_EPSILON * fabs(t)) || !(hh > 0)) { status = MP_(ERR_UNDERFLOW); break; }
      ++attempts;
      left = 0;
      err = ta_step(&sg, dp8, t, hh, x, kk, st_tau, x_new, &h_lambda, &left);
      if (!(err <= 1)) {     /* rejected (a NaN too): shrink, never grow */
        h = hh * (isfinite(err) ? fmax(TA_FAC_MIN, TA_SAFETY * pow(err, -alpha)) : TA_FAC_MIN);
        rejected = 1;
        ++rejected_count;
        continue;
      }
      /* dense holds the accepted step's dense output once dense_ok (built when first needed) */
      dense_ok = 0;
      switched = 0;
      if (!sg.sampled && left) {     /* a force may have crossed its limit: find where, end the step there */
        mm = ta_dense(&sg, dp8, t, hh, x, x_new, kk, dense);
        dense_ok = 1;
        if (switch_in(&sg, dense, mm, hh, &lo, &hi, next_pattern)) {
          if (lo > 0) {     /* the retaken step is an attempt of its own, within the limit too */
            if (attempts >= limit) { status = out_of_attempts; break; }
            ++attempts;
            left = 0;
            err = ta_step(&sg, dp8, t, lo * hh, x, kk, st_tau, x_new, &unused_hl, &left);
            if (!isfinite(err) || !all_finite_(x_new, width_(&lp))) {
              P_(i_dense_at)(dense, mm, lo, x_new);
              err = 1;
            }
            hh *= lo;
            last = 0;
            dense_ok = 0;     /* the dense output was the whole step's */
          } else {    /* at the step's start (the pattern was found there): switch, step again */
            memcpy(sg.pattern, next_pattern, sizeof sg.pattern);
            left = 0;
            if (ta_rhs(&sg, t, x, kk[0], st_tau[0], &left)) { status = MP_(ERR_NONFINITE_RESULT); break; }
            continue;
          }
          switched = 1;
        }
      }
      /* accepted: the PI controller proposes the next step (a step cut at a switch keeps the proposal) */
      if (!switched) {
        fac = err == 0 ? TA_FAC_MAX : TA_SAFETY * pow(err, -alpha) * pow(err_old, TA_PI_BETA);
        fac = fmin(TA_FAC_MAX, fmax(TA_FAC_MIN, fac));
        h = rejected ? fmin(hh * fac, hh) : hh * fac;
        err_old = fmax(err, TA_ERR_OLD_MIN);
      }
      rejected = 0;
      ++accepted;
      /* Hairer's stiffness test (TA_STIFF_STEPS in a row beyond the stability boundary) counts the
       * run as having turned stiff, and the pair goes on: its steps are then limited by stability,
       * not accuracy, and stay accurate (the truth plant has no implicit method to switch to); a
       * run that cannot afford them ends ERR_RUNAWAY at its budget */
      if (h_lambda > (dp8 ? TA_DP8_STIFF_RADIUS : TA_DP5_STIFF_RADIUS)) {
        calm_hits = 0;
        if (++stiff_hits >= TA_STIFF_STEPS) stiff = 1;
      } else if (++calm_hits >= TA_CALM_STEPS) stiff_hits = 0;
      /* the step's energy, saturation time and forces (continuous: its stages') */
      if (sg.sampled) {
        for (i = 0; i < MP_(NTAU); ++i) m->energy += hh * (double)applied[i] * (double)applied[i];
      } else {
        m->energy += step_energy(dp8, hh, st_tau);
        for (j = 0; j <= ns; ++j)
          for (i = 0; i < MP_(NTAU); ++i)
            if (fabs((double)st_tau[j][i]) > m->peak[i]) m->peak[i] = fabs((double)st_tau[j][i]);
      }
      for (i = 0; i < MP_(NTAU); ++i)
        if (sat[i]) m->sat_time[i] += hh;
      if (!isfinite(m->energy)) { status = MP_(ERR_NONFINITE_RESULT); break; }
      t_old = t;
      memcpy(x_old, x, sizeof x_old);
      memcpy(x, x_new, sizeof x);
      t = last ? t_end_seg : t_old + hh;
      e_old = e;
      e = distance_(x);
      if (!isfinite(e)) { status = MP_(ERR_NONFINITE_RESULT); break; }
      if (e < m->e_min) m->e_min = e;
      /* after the arrival (station keeping): the hold, on the dense output near the radius */
      if (arrived) {     /* e may pass the worst so far, or leave the radius of the final hold, inside the step */
        double top_e = fmax(e_old, e), watch = m->e_hold_max;
        if (!isnan(m->t_settled)) watch = fmin(watch, tr->hold_radius);
        if (within_reach(&sg, hh, x_old, x, watch - top_e)) {
          if (!dense_ok) mm = ta_dense(&sg, dp8, t_old, hh, x_old, x, kk, dense);
          dense_ok = 1;
          top_e = fmax(top_e, hold_scan(dense, mm, 0, t_old, hh, e, tr->hold_radius, m));
        } else if (e > m->e_hold_max) m->e_hold_max = e;
        if (top_e > tr->hold_radius) {
          if (e < opt->e_stop && !dense_ok) {
            mm = ta_dense(&sg, dp8, t_old, hh, x_old, x, kk, dense);
            dense_ok = 1;
          }
          hold_lost(m, dense, mm, t_old, hh, t, e, opt->e_stop);
        } else if (isnan(m->t_settled)) {    /* it left: a new arrival starts the final hold again */
          double a_in = 0, b_in = 1, low = fmin(e_old, e);
          int in = e < opt->e_stop;
          if (!in && within_reach(&sg, hh, x_old, x, low - opt->e_stop)) {
            if (!dense_ok) mm = ta_dense(&sg, dp8, t_old, hh, x_old, x, kk, dense);
            dense_ok = 1;
            in = dip_in(dense, mm, opt->e_stop, &a_in, &b_in, &low);
          }
          if (in) {
            if (!dense_ok) mm = ta_dense(&sg, dp8, t_old, hh, x_old, x, kk, dense);
            dense_ok = 1;
            m->t_settled = P_(i_locate_in)(dense, mm, t_old, hh, a_in, b_in, opt->e_stop);
          }
        }
      }
      /* the arrival, at the step's end or at a dip inside it, on the dense output */
      lo = 0;
      hi = 1;
      dipped = 0;
      e_low = fmin(e_old, e);
      if (!arrived && !(e < opt->e_stop) && within_reach(&sg, hh, x_old, x, e_low - opt->e_stop)) {
        if (!dense_ok) mm = ta_dense(&sg, dp8, t_old, hh, x_old, x, kk, dense);
        dense_ok = 1;
        dipped = dip_in(dense, mm, opt->e_stop, &lo, &hi, &e_low);
        if (e_low < m->e_min) m->e_min = e_low;
      }
      if (!arrived && (dipped || e < opt->e_stop)) {
        if (!dense_ok) mm = ta_dense(&sg, dp8, t_old, hh, x_old, x, kk, dense);
        dense_ok = 1;
        t_a = P_(i_locate_in)(dense, mm, t_old, hh, lo, hi, opt->e_stop);
        if (hold) {     /* the run goes on from the step's end; the rest of the step is the hold's */
          m->t_arrival = t_a;
          hold_start(m, t_a, opt->e_stop, e);
          if (t_a < t && hold_scan(dense, mm, (t_a - t_old) / hh, t_old, hh, e, tr->hold_radius, m) > tr->hold_radius)
            hold_lost(m, dense, mm, t_old, hh, t, e, opt->e_stop);
        } else {
          if (t_a < t) {     /* the state at the arrival: one more step of the pair from the step's start */
            int ignored = 0;     /* kk[0] is still f(x_old); the rows below read the dense output */
            err = ta_step(&sg, dp8, t_old, t_a - t_old, x_old, kk, st_tau, y, &unused_hl, &ignored);
            if (!isfinite(err) || !all_finite_(y, width_(&lp))) P_(i_dense_at)(dense, mm, (t_a - t_old) / hh, y);
            memcpy(x, y, sizeof x);
            t = t_a;
          }
          m->t_arrival = t;
        }
        arrived = 1;
        if (distance_(x) < m->e_min) m->e_min = distance_(x);
      }
      /* rows at the sampling instants of the step, from its dense output; an instant within
       * SAMPLE_TOL dt after the step's end is at it (instant_of, as the RK4 loop's: j sample_dt and
       * n dt round apart), its row the step's end, before the next hold's update */
      for (j = rw->last_instant + 1; rw->samples && j <= instant_of(rw, t); ++j) {
        tj = fmin((double)j * opt->sample_dt, opt->t_final);
        if (tj >= t) { memcpy(y, x, sizeof y); tj = t; }
        else {
          if (!dense_ok) mm = ta_dense(&sg, dp8, t_old, hh, x_old, x_new, kk, dense);
          dense_ok = 1;
          P_(i_dense_at)(dense, mm, (tj - t_old) / hh, y);
        }
        if (sg.sampled) put_row(rw, tj, y, applied, meas);
        else {
          row_forces(&sg, y, row_tau, row_meas);
          put_row(rw, tj, y, row_tau, row_meas);
        }
        rw->last_instant = j;
      }
      if (status || (arrived && !hold)) break;
      /* continuous control: the forces at the step's end, and the pattern after a switch */
      if (!sg.sampled) {
        for (i = 0; i < MP_(NTAU) && !first; ++i)
          m->tv[i] += fabs((double)st_tau[ns][i] - (double)applied[i]);
        first = 0;
        memcpy(applied, st_tau[ns], sizeof applied);
        for (i = 0; i < MP_(NS); ++i) meas[i] = (P_(real))((double)x[i] + lp.noise[i]);
        if (switched) {
          memcpy(sg.pattern, next_pattern, sizeof sg.pattern);
          for (i = 0; i < MP_(NTAU); ++i) sat[i] = sg.pattern[i] != 0;
          left = 0;
          if (ta_rhs(&sg, t, x, kk[0], st_tau[0], &left)) { status = MP_(ERR_NONFINITE_RESULT); break; }
          memcpy(applied, st_tau[0], sizeof applied);
          continue;
        }
      }
      memcpy(kk[0], kk[ns], sizeof kk[0]);    /* FSAL */
      memcpy(st_tau[0], st_tau[ns], sizeof st_tau[0]);
    }
    if (status || (arrived && !hold)) break;
    b[0] = b1[0];
    b[1] = b1[1];
    n = n_end;
    t = t_end_seg;
  }
  if (rw->n_rows > 0 && rw->t_last_row != t) put_row(rw, t, x, applied, meas);
  end_run(&lp, x, status, arrived, stiff, t, accepted, 0, rw, m, res);
  if (res) {
    res->n_rejected = rejected_count;
    res->n_rhs = sg.n_rhs;
    res->t_arrival = arrived ? m->t_arrival : -1;
    res->method_used = dp8 ? MP_(METHOD_DOP853) : MP_(METHOD_DOPRI5);
    res->t_switch = -1;
    res->h_last = h;
  }
}
