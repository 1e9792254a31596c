/* The integrators, their step control, dense output and arrival, the same for every spec: written
 * once here and copied as they are into <stem>_adaptive.c, between the spec's tables above
 * (derivations/c/templates/adaptive.c.j2) and its laws' right-hand sides and steppers below
 * (derivations/c/templates/adaptive_laws.c.j2). Every prefixed name is P_(name) or MP_(NAME)
 * (<stem>_private.h), so the symbols are the spec's own. */

/* defined below, per law (adaptive_laws.c.j2) */
static int jacobian(int law, const P_(real) s[MP_(NS)], const P_(real) *p, const P_(real) *k,
                    const P_(real) *in, P_(real) J[MP_(NS) * MP_(NS)]);
static double explicit_step(const P_(run) *run, int method, const P_(real) s[MP_(NS)],
                            const P_(real) f0[MP_(NS)], double e_s, double h, P_(real) k[16][MP_(NS)],
                            P_(real) s_new[MP_(NS)], double *e_new, double *h_lambda, long *n_rhs);

static int all_finite(const P_(real) *a, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(a[i])) return 0;
  return 1;
}

/* hypot: x^2 + y^2 would overflow above |x| of about 1e154 (1e19 in float) */
P_(real) P_(i_distance)(const P_(real) s[MP_(NS)]) {
  return hypot(s[0], s[1]);
}

void P_(i_put_sample)(P_(run) *run, double t, const P_(real) s[MP_(NS)]) {
  double *row;
  int i;
  if (run->res.n_samples >= run->max_samples) {   /* never reached when max_samples >= max_rows */
    ++run->res.n_dropped;
    return;
  }
  row = run->samples + MP_(ROW) * run->res.n_samples;
  row[0] = t;
  for (i = 0; i < MP_(NS); ++i) row[1 + i] = (double)s[i];
  ++run->res.n_samples;
  run->t_last_row = t;
}

/* The error weights of each state group, atol + rtol S with S the larger of the group's scale at
 * two states a and b: e for a position (g[0]), 1 for an angle (g[1]), |nu|_1 + e for a velocity
 * (g[2]) (docs/integrators.md); e_* the distances, v_* the velocities' |nu|_1. */
static void group_weights(const P_(sim_options) *opt, double e_a, double e_b, double v_a, double v_b,
                          double g[3]) {
  g[0] = opt->atol + opt->rtol * fmax(e_a, e_b);
  g[1] = opt->atol + opt->rtol;
  g[2] = opt->atol + opt->rtol * fmax(v_a + e_a, v_b + e_b);
}

/* An angular rate's weight between its values a and b (SCALE 3): atol + rtol (max |.| + RATE_FLOOR). */
static double rate_weight(const P_(sim_options) *opt, double a, double b) {
  return opt->atol + opt->rtol * (fmax(fabs(a), fabs(b)) + RATE_FLOOR);
}

/* The error weights sc_i of each state between a and b: its group's (group_weights), an angular
 * rate's its own (rate_weight). */
static void weights(const P_(sim_options) *opt, const P_(real) a[MP_(NS)], const P_(real) b[MP_(NS)],
                    double sc[MP_(NS)]) {
  double va = 0, vb = 0, g[3];
  int i;
  for (i = 0; i < MP_(NS); ++i)
    if (SCALE[i] >= 2) { va += fabs((double)a[i]); vb += fabs((double)b[i]); }
  group_weights(opt, hypot((double)a[0], (double)a[1]), hypot((double)b[0], (double)b[1]), va, vb, g);
  for (i = 0; i < MP_(NS); ++i)
    sc[i] = SCALE[i] == 3 ? rate_weight(opt, (double)a[i], (double)b[i]) : g[SCALE[i]];
}

/* Hairer's RMS norm of v / sc (a NaN propagates and fails every test). */
static double rms(const double v[MP_(NS)], const double sc[MP_(NS)]) {
  double sum = 0, q;
  int i;
  for (i = 0; i < MP_(NS); ++i) {
    q = v[i] / sc[i];
    sum += q * q;
  }
  return sqrt(sum / MP_(NS));
}

/* The error weights between a and b (weights), for the truth plant's steppers
 * (runtime/truth_adaptive.c), which weigh their errors as this file's do. */
void P_(i_error_weights)(const P_(sim_options) *opt, const P_(real) *a, const P_(real) *b, double *sc) {
  weights(opt, a, b, sc);
}

static int order_of(int method) {
  return method == MP_(METHOD_DOP853) ? DP8_ORDER : method == MP_(METHOD_RODAS4) ? ROS_ORDER : DP5_ORDER;
}

/* terms of the dense output beyond s_old: cubic Hermite 3, DOPRI5 4, DOP853 7 */
static int dense_terms(int method) {
  return method == MP_(METHOD_DOP853) ? 7 : method == MP_(METHOD_DOPRI5) ? 4 : 3;
}

/* LU with partial pivoting of G (NS x NS, column-major, in place); 0 when singular. */
static int lu(double G[MP_(NS) * MP_(NS)], int piv[MP_(NS)]) {
  int i, j, r, best;
  double m, t;
  for (j = 0; j < MP_(NS); ++j) {
    best = j;
    for (i = j + 1; i < MP_(NS); ++i)
      if (fabs(G[i + MP_(NS) * j]) > fabs(G[best + MP_(NS) * j])) best = i;
    piv[j] = best;
    if (!(fabs(G[best + MP_(NS) * j]) > 0) || !isfinite(G[best + MP_(NS) * j])) return 0;
    if (best != j)
      for (r = 0; r < MP_(NS); ++r) {
        t = G[j + MP_(NS) * r]; G[j + MP_(NS) * r] = G[best + MP_(NS) * r]; G[best + MP_(NS) * r] = t;
      }
    for (i = j + 1; i < MP_(NS); ++i) {
      m = G[i + MP_(NS) * j] /= G[j + MP_(NS) * j];
      for (r = j + 1; r < MP_(NS); ++r) G[i + MP_(NS) * r] -= m * G[j + MP_(NS) * r];
    }
  }
  return 1;
}

static void lu_solve(const double G[MP_(NS) * MP_(NS)], const int piv[MP_(NS)], double b[MP_(NS)]) {
  int i, j;
  double t;
  for (i = 0; i < MP_(NS); ++i) {
    t = b[i]; b[i] = b[piv[i]]; b[piv[i]] = t;
  }
  for (i = 1; i < MP_(NS); ++i)
    for (j = 0; j < i; ++j) b[i] -= G[i + MP_(NS) * j] * b[j];
  for (i = MP_(NS) - 1; i >= 0; --i) {
    for (j = i + 1; j < MP_(NS); ++j) b[i] -= G[i + MP_(NS) * j] * b[j];
    b[i] /= G[i + MP_(NS) * i];
  }
}

/* One RODAS4 step from (s, f0) with J = J(s): k holds the stages K_i; s_new and, when the step
 * passes (error <= 1), f_new = f(s_new). Returns the error norm, INFINITY when G is singular or a
 * value is not finite. */
static double rosenbrock_step(const P_(run) *run, const P_(real) s[MP_(NS)], const P_(real) f0[MP_(NS)],
                              const P_(real) J[MP_(NS) * MP_(NS)], double h, P_(real) k[16][MP_(NS)],
                              P_(real) s_new[MP_(NS)], P_(real) f_new[MP_(NS)], long *n_rhs) {
  double G[MP_(NS) * MP_(NS)], b[MP_(NS)], sc[MP_(NS)], err[MP_(NS)], acc, d;
  P_(real) y[MP_(NS)], fy[MP_(NS)];
  int piv[MP_(NS)], i, j, c;
  for (i = 0; i < MP_(NS) * MP_(NS); ++i) G[i] = -(double)J[i];
  for (i = 0; i < MP_(NS); ++i) G[i + MP_(NS) * i] += 1.0 / (h * ROS_GAMMA);
  if (!lu(G, piv)) return INFINITY;
  for (i = 0; i < ROS_STAGES; ++i) {
    if (i == 0) memcpy(fy, f0, sizeof fy);
    else {
      for (c = 0; c < MP_(NS); ++c) {
        acc = 0;
        for (j = 0; j < i; ++j) acc += ROS_A[i][j] * (double)k[j][c];
        y[c] = (P_(real))((double)s[c] + acc);
      }
      ++*n_rhs;
      if (P_(i_rhs)(run->law, y, run->p, run->k, run->in, fy)) return INFINITY;
    }
    for (c = 0; c < MP_(NS); ++c) {
      acc = (double)fy[c];
      for (j = 0; j < i; ++j) acc += ROS_C[i][j] / h * (double)k[j][c];
      b[c] = acc;
    }
    lu_solve(G, piv, b);
    for (c = 0; c < MP_(NS); ++c) k[i][c] = (P_(real))b[c];
  }
  for (c = 0; c < MP_(NS); ++c) {
    acc = 0;
    for (j = 0; j < ROS_STAGES; ++j) acc += ROS_M[j] * (double)k[j][c];
    s_new[c] = (P_(real))((double)s[c] + acc);
    err[c] = (double)k[ROS_STAGES - 1][c];   /* the embedded solution is s_new - K_6 */
  }
  if (!all_finite(s_new, MP_(NS))) return INFINITY;
  weights(&run->opt, s, s_new, sc);
  d = rms(err, sc);
  if (!isfinite(d)) return INFINITY;
  if (d <= 1) {
    ++*n_rhs;
    if (P_(i_rhs)(run->law, s_new, run->p, run->k, run->in, f_new)) return INFINITY;
  }
  return d;
}

/* The interpolant over a step of length h from s0: s(theta) = s0 + theta (F0 + (1 - theta) (F1 +
 * theta (F2 + (1 - theta) (F3 + ...)))), dense[0] = s0, dense[1 + i] = F_i, m terms. */
static void dense_at(P_(real) dense[8][MP_(NS)], int m, double theta, P_(real) out[MP_(NS)]) {
  double acc;
  int c, i;
  for (c = 0; c < MP_(NS); ++c) {
    acc = (double)dense[m][c];
    for (i = m - 2; i >= 0; --i) acc = (double)dense[1 + i][c] + (i % 2 == 0 ? 1 - theta : theta) * acc;
    out[c] = (P_(real))((double)dense[0][c] + theta * acc);
  }
}

/* The cubic Hermite terms from (s0, f0), (s1, f1): F0 = s1 - s0, F1 = h f0 - F0,
 * F2 = 2 F0 - h (f0 + f1), the first three of DOPRI5's and DOP853's too. */
static void hermite(const P_(real) s0[MP_(NS)], const P_(real) f0[MP_(NS)], const P_(real) s1[MP_(NS)],
                    const P_(real) f1[MP_(NS)], double h, P_(real) dense[8][MP_(NS)]) {
  double d;
  int c;
  for (c = 0; c < MP_(NS); ++c) {
    d = (double)s1[c] - (double)s0[c];
    dense[0][c] = s0[c];
    dense[1][c] = (P_(real))d;
    dense[2][c] = (P_(real))(h * (double)f0[c] - d);
    dense[3][c] = (P_(real))(2 * d - h * ((double)f0[c] + (double)f1[c]));
  }
}

/* The instant in [t0 + lo h, t0 + hi h] where e falls below e_stop on the interpolant, given
 * e >= e_stop at lo and e < e_stop at hi: bisection to ARRIVAL_TOL, the end where e < e_stop. */
static double locate_in(P_(real) dense[8][MP_(NS)], int m, double t0, double h, double lo, double hi,
                        double e_stop) {
  P_(real) y[MP_(NS)];
  double mid;
  int it;
  for (it = 0; it < ARRIVAL_ITERATIONS && (hi - lo) * h > ARRIVAL_TOL; ++it) {
    mid = 0.5 * (lo + hi);
    dense_at(dense, m, mid, y);
    if (P_(i_distance)(y) < e_stop) hi = mid;
    else lo = mid;
  }
  return t0 + hi * h;
}

double P_(i_locate_in)(P_(real) dense[8][MP_(NS)], int m, double t0, double h, double lo, double hi, double e_stop) {
  return locate_in(dense, m, t0, h, lo, hi, e_stop);
}

void P_(i_dense_at)(P_(real) dense[8][MP_(NS)], int m, double theta, P_(real) out[MP_(NS)]) {
  dense_at(dense, m, theta, out);
}

void P_(i_hermite)(const P_(real) s0[MP_(NS)], const P_(real) f0[MP_(NS)], const P_(real) s1[MP_(NS)],
                   const P_(real) f1[MP_(NS)], double h, P_(real) dense[8][MP_(NS)]) {
  hermite(s0, f0, s1, f1, h, dense);
}

static double locate(P_(real) dense[8][MP_(NS)], int m, double t0, double h, double e_stop) {
  return locate_in(dense, m, t0, h, 0, 1, e_stop);
}

double P_(i_hermite_arrival)(int law, const P_(real) s0[MP_(NS)], const P_(real) s1[MP_(NS)],
    const P_(real) *p, const P_(real) *k, const P_(real) *in, double t0, double h, double e_stop,
    long *n_rhs) {
  P_(real) f0[MP_(NS)], f1[MP_(NS)], dense[8][MP_(NS)];
  *n_rhs += 2;
  if (P_(i_rhs)(law, s0, p, k, in, f0) || P_(i_rhs)(law, s1, p, k, in, f1)) return t0 + h;
  hermite(s0, f0, s1, f1, h, dense);
  return locate(dense, 3, t0, h, e_stop);
}

/* The dense output of the last accepted step (taken by `method`), built once when first needed:
 * DOP853's costs 3 more evaluations; if one is not finite the cubic Hermite stands in. */
static int build_dense(P_(run) *run, int method) {
  P_(adaptive) *ad = &run->ad;
  P_(real) y[MP_(NS)];
  const P_(real) *f_new = method == MP_(METHOD_RODAS4) ? ad->f : ad->k[method == MP_(METHOD_DOP853) ? DP8_STAGES : DP5_STAGES];
  double h = ad->h_old, acc;
  int m = dense_terms(method), i, j, c;
  hermite(ad->s_old, ad->f_old, run->s, f_new, h, ad->dense);
  if (method == MP_(METHOD_DOPRI5))
    for (c = 0; c < MP_(NS); ++c) {
      acc = 0;
      for (j = 0; j <= DP5_STAGES; ++j) acc += DP5_D[j] * (double)ad->k[j][c];
      ad->dense[4][c] = (P_(real))(h * acc);
    }
  if (method == MP_(METHOD_DOP853)) {
    for (i = DP8_STAGES + 1; i < 16 && m == 7; ++i) {
      for (c = 0; c < MP_(NS); ++c) {
        acc = 0;
        for (j = 0; j < i; ++j) acc += DP8_A[i][j] * (double)ad->k[j][c];
        y[c] = (P_(real))((double)ad->s_old[c] + h * acc);
      }
      ++run->res.n_rhs;
      if (P_(i_rhs)(run->law, y, run->p, run->k, run->in, ad->k[i])) m = 3;
    }
    for (i = 0; i < 4 && m == 7; ++i)
      for (c = 0; c < MP_(NS); ++c) {
        acc = 0;
        for (j = 0; j < 16; ++j) acc += DP8_D[i][j] * (double)ad->k[j][c];
        ad->dense[4 + i][c] = (P_(real))(h * acc);
      }
  }
  ad->dense_ready = 1;
  return m;
}

/* Hairer's initial step (hinit of dopri5.f) from x and f0 = f(x), in two halves around the one
 * evaluation f1 = f(y1) it needs, so that the ideal plant and the truth plant
 * (runtime/truth_adaptive.c), whose right-hand sides differ, share it: i_hinit_trial returns the
 * trial step h and y1 = x + h f0; i_hinit the step from f1 (NULL: its evaluation failed). */
static void hinit_norms(const P_(sim_options) *opt, const P_(real) x[MP_(NS)], const P_(real) f0[MP_(NS)],
                        double sc[MP_(NS)], double *dnf, double *dny) {
  double v[MP_(NS)];
  int c;
  weights(opt, x, x, sc);
  for (c = 0; c < MP_(NS); ++c) v[c] = (double)f0[c];
  *dnf = rms(v, sc);
  for (c = 0; c < MP_(NS); ++c) v[c] = (double)x[c];
  *dny = rms(v, sc);
}

double P_(i_hinit_trial)(const P_(sim_options) *opt, const P_(real) x[MP_(NS)], const P_(real) f0[MP_(NS)],
                         double hmax, P_(real) y1[MP_(NS)]) {
  double sc[MP_(NS)], dnf, dny, h;
  int c;
  hinit_norms(opt, x, f0, sc, &dnf, &dny);
  h = (dnf <= 1e-5 || dny <= 1e-5) ? 1e-6 : 0.01 * dny / dnf;
  h = fmin(h, hmax);
  for (c = 0; c < MP_(NS); ++c) y1[c] = (P_(real))((double)x[c] + h * (double)f0[c]);
  return h;
}

double P_(i_hinit)(const P_(sim_options) *opt, const P_(real) x[MP_(NS)], const P_(real) f0[MP_(NS)],
                   const P_(real) *f1, double h, int order, double hmax) {
  double sc[MP_(NS)], v[MP_(NS)], dnf, dny, der2, der12, h1;
  int c;
  if (!f1) return fmin(1e-6, hmax);
  hinit_norms(opt, x, f0, sc, &dnf, &dny);
  for (c = 0; c < MP_(NS); ++c) v[c] = ((double)f1[c] - (double)f0[c]) / h;
  der2 = rms(v, sc);
  der12 = fmax(der2, dnf);
  h1 = der12 <= 1e-15 ? fmax(1e-6, h * 1e-3) : pow(0.01 / der12, 1.0 / order);
  h = fmin(fmin(100 * h, h1), hmax);
  return isfinite(h) && h > 0 ? h : fmin(1e-6, hmax);
}

/* The ideal run's initial step: one more evaluation. */
static double initial_step(P_(run) *run, int order) {
  P_(adaptive) *ad = &run->ad;
  P_(real) y1[MP_(NS)], f1[MP_(NS)];
  double hmax = run->opt.t_final - run->t, h = P_(i_hinit_trial)(&run->opt, run->s, ad->f, hmax, y1);
  ++run->res.n_rhs;
  return P_(i_hinit)(&run->opt, run->s, ad->f, P_(i_rhs)(run->law, y1, run->p, run->k, run->in, f1) ? NULL : f1, h,
                     order, hmax);
}

int P_(i_adaptive_start)(P_(run) *run) {
  P_(adaptive) *ad = &run->ad;
  memset(ad, 0, sizeof *ad);
  ad->method = run->opt.method != MP_(METHOD_AUTO) ? run->opt.method
               : run->opt.rtol <= AUTO_HIGH_ORDER_RTOL ? MP_(METHOD_DOP853) : MP_(METHOD_DOPRI5);
  ad->h = run->opt.h0;
  ad->err_old = ERR_OLD_MIN;
  run->res.method_used = ad->method;
  return MP_(OK);
}

static void finish(P_(run) *run, int status) {
  run->res.status = status;
  run->res.finished = 1;
}

/* One step attempt of the method now in use; returns its error norm and fills s_new, f_new. */
static double attempt(P_(run) *run, double h, double e_s, P_(real) s_new[MP_(NS)], P_(real) f_new[MP_(NS)],
                      double *e_new, double *h_lambda) {
  P_(adaptive) *ad = &run->ad;
  double err;
  *h_lambda = 0;
  if (ad->method != MP_(METHOD_RODAS4)) {
    err = explicit_step(run, ad->method, run->s, ad->f, e_s, h, ad->k, s_new, e_new, h_lambda, &run->res.n_rhs);
    if (err <= 1) memcpy(f_new, ad->k[ad->method == MP_(METHOD_DOP853) ? DP8_STAGES : DP5_STAGES], sizeof(ad->f));
    return err;
  }
  if (!ad->have_jac) {
    ++run->res.n_jac;
    if (jacobian(run->law, run->s, run->p, run->k, run->in, ad->jac)) return INFINITY;
    ad->have_jac = 1;
  }
  err = rosenbrock_step(run, run->s, ad->f, ad->jac, h, ad->k, s_new, f_new, &run->res.n_rhs);
  if (err <= 1) *e_new = P_(i_distance)(s_new);
  return err;
}

/* Rows at the sampling instants j sample_dt in (t_old, t] of the step just accepted, from its
 * dense output; each raises last_instant, so their number is bounded by n_instants. The dense
 * output can overflow where the step's ends are finite (a huge atol lets h grow unchecked): such
 * a row is not written and the run ends with MP_(ERR_NONFINITE_RESULT) at the step's end. */
static void samples_of_step(P_(run) *run, int method, int *m) {
  P_(adaptive) *ad = &run->ad;
  P_(real) y[MP_(NS)];
  double tj;
  long j;
  for (j = run->last_instant + 1; j <= run->sched.n_instants; ++j) {
    tj = fmin((double)j * run->opt.sample_dt, run->opt.t_final);
    if (tj > run->t) break;
    if (tj == run->t) P_(i_put_sample)(run, tj, run->s);
    else {
      if (!ad->dense_ready) *m = build_dense(run, method);
      dense_at(ad->dense, *m, (tj - ad->t_old) / ad->h_old, y);
      if (!all_finite(y, MP_(NS))) { finish(run, MP_(ERR_NONFINITE_RESULT)); return; }
      P_(i_put_sample)(run, tj, y);
    }
    run->last_instant = j;
  }
}

/* e can fall below e_stop inside a step and rise again before its end (a vehicle that crosses the
 * ball around the target still moving): the sampling instants inside the step are checked on its
 * dense output too. Returns 1 with the bracket [lo, hi] (fractions of the step) of the first such
 * instant; the loop is bounded by the schedule's n_instants. A dip shorter than sample_dt that no
 * instant sees is not detected, as with any check at discrete instants. */
static int dip(P_(run) *run, int method, int *m, double *lo, double *hi) {
  P_(adaptive) *ad = &run->ad;
  P_(real) y[MP_(NS)];
  double tj, theta, prev = 0;
  long j;
  for (j = run->last_instant + 1; j <= run->sched.n_instants; ++j) {
    tj = fmin((double)j * run->opt.sample_dt, run->opt.t_final);
    if (tj >= run->t) break;
    if (!ad->dense_ready) *m = build_dense(run, method);
    theta = (tj - ad->t_old) / ad->h_old;
    dense_at(ad->dense, *m, theta, y);
    if (P_(i_distance)(y) < run->opt.e_stop) {
      *lo = prev;
      *hi = theta;
      return 1;
    }
    prev = theta;
  }
  return 0;
}

/* After an accepted step with e < e_stop at its end or at the instant `hi` of it: the arrival on
 * its dense output in [lo, hi], and the state there by one more step of the same method from the
 * step's start. */
static void arrive(P_(run) *run, int method, int *m, double lo, double hi) {
  P_(adaptive) *ad = &run->ad;
  P_(real) y[MP_(NS)], f_unused[MP_(NS)];
  double t_a, h_a, hl, e_unused;
  long n_rhs = 0;
  if (!ad->dense_ready) *m = build_dense(run, method);
  t_a = locate_in(ad->dense, *m, ad->t_old, ad->h_old, lo, hi, run->opt.e_stop);
  h_a = t_a - ad->t_old;
  if (t_a < run->t && h_a > 0) {
    double err = method == MP_(METHOD_RODAS4)
        ? rosenbrock_step(run, ad->s_old, ad->f_old, ad->jac, h_a, ad->k, y, f_unused, &n_rhs)
        : explicit_step(run, method, ad->s_old, ad->f_old, P_(i_distance)(ad->s_old), h_a, ad->k, y, &e_unused,
                        &hl, &n_rhs);
    run->res.n_rhs += n_rhs;
    /* the dense output stands in when the step is refused (its stages were overwritten, so it
     * is no longer needed after this) */
    if (!isfinite(err) || !all_finite(y, MP_(NS))) dense_at(ad->dense, *m, h_a / ad->h_old, y);
    memcpy(run->s, y, sizeof y);
    run->t = t_a;
  }
  run->res.arrived = 1;
  run->res.t_arrival = run->t;
}

void P_(i_dopri5_arrival)(int law, const P_(real) *p, const P_(real) *k, const P_(real) *in,
    const P_(sim_options) *opt, P_(real) stages[7][MP_(NS)], const P_(real) s_old[MP_(NS)],
    P_(real) s[MP_(NS)], double t_old, double h, double *t) {
  P_(run) r;
  int m = dense_terms(MP_(METHOD_DOPRI5)), i;
  memset(&r, 0, sizeof r);
  r.law = law;
  memcpy(r.p, p, sizeof r.p);
  for (i = 0; i < MP_(NK_MAX) + 1; ++i) r.k[i] = k && i < NK_OF(law) ? k[i] : 0;
  for (i = 0; i < MP_(NIN_MAX) + 1; ++i) r.in[i] = in && i < NIN_OF(law) ? in[i] : 0;
  r.opt = *opt;
  memcpy(r.ad.s_old, s_old, sizeof r.ad.s_old);
  memcpy(r.ad.f_old, stages[0], sizeof r.ad.f_old);
  for (i = 0; i < 7; ++i) memcpy(r.ad.k[i], stages[i], sizeof r.ad.k[i]);
  r.ad.t_old = t_old;
  r.ad.h_old = h;
  memcpy(r.s, s, sizeof r.s);
  r.t = t_old + h;
  arrive(&r, MP_(METHOD_DOPRI5), &m, 0, 1);
  memcpy(s, r.s, sizeof r.s);
  *t = r.t;
}

int P_(i_adaptive_advance)(P_(run) *run, long max_steps) {
  P_(adaptive) *ad = &run->ad;
  const P_(sim_options) *opt = &run->opt;
  P_(real) s_new[MP_(NS)], f_new[MP_(NS)];
  const long limit = opt->max_steps > 0 ? opt->max_steps : (long)MP_(MAX_STEPS);
  double h, err, e, e_new = 0, h_lambda, fac, alpha, lo, hi;
  /* the distance of run->s, carried from step to step (run->s changes only when a step is accepted) */
  double e_s = P_(i_distance)(run->s);
  long i;
  int was_finished = run->res.finished, last, method, m, order;
  for (i = 0; i < max_steps && !run->res.finished; ++i) {
    if (!ad->have_f) {    /* the run's first attempt */
      e = P_(i_distance)(run->s);
      if (!isfinite(e)) { finish(run, MP_(ERR_NONFINITE_RESULT)); break; }
      if (e < opt->e_stop) { run->res.arrived = 1; run->res.t_arrival = run->t; finish(run, MP_(OK)); break; }
      ++run->res.n_rhs;
      if (P_(i_rhs)(run->law, run->s, run->p, run->k, run->in, ad->f)) { finish(run, MP_(ERR_NONFINITE_RESULT)); break; }
      ad->have_f = 1;
      if (!(ad->h > 0)) ad->h = initial_step(run, order_of(ad->method));
    }
    if (run->t >= opt->t_final) { finish(run, MP_(OK)); break; }
    if (ad->attempts >= limit) { finish(run, MP_(ERR_MAX_STEPS_RUN)); break; }
    h = ad->h;
    last = run->t + 1.01 * h >= opt->t_final;   /* as Hairer: never leave a sliver before t_final */
    if (last) h = opt->t_final - run->t;
    if (!(h > 16 * REAL_EPS * fabs(run->t)) || !(h > 0)) {
      finish(run, ad->nonfinite ? MP_(ERR_NONFINITE_RESULT) : MP_(ERR_UNDERFLOW));
      break;
    }
    ++ad->attempts;
    method = ad->method;
    /* what ran: auto's switch counts from RODAS4's first attempt, never from a test that fired on
     * the run's last step */
    if (method == MP_(METHOD_RODAS4) && opt->method == MP_(METHOD_AUTO) && run->res.t_switch < 0)
      run->res.t_switch = run->t;
    run->res.method_used = method;
    order = order_of(method);
    alpha = 1.0 / order - 0.75 * PI_BETA;
    err = attempt(run, h, e_s, s_new, f_new, &e_new, &h_lambda);
    if (!(err <= 1)) {    /* rejected (a NaN too): shrink, never grow */
      ad->nonfinite = !isfinite(err);
      fac = isfinite(err) ? fmax(FAC_MIN, SAFETY * pow(err, -alpha)) : FAC_MIN;
      ad->h = h * fac;
      ad->rejected = 1;
      ++run->res.n_rejected;
      continue;
    }
    ad->nonfinite = 0;
    /* accepted: the PI controller proposes the next step */
    fac = err == 0 ? FAC_MAX : SAFETY * pow(err, -alpha) * pow(ad->err_old, PI_BETA);
    fac = fmin(FAC_MAX, fmax(FAC_MIN, fac));
    ad->h = ad->rejected ? fmin(h * fac, h) : h * fac;
    ad->err_old = fmax(err, ERR_OLD_MIN);
    ad->rejected = 0;
    memcpy(ad->s_old, run->s, sizeof ad->s_old);
    memcpy(ad->f_old, ad->f, sizeof ad->f_old);
    ad->t_old = run->t;
    ad->h_old = h;
    memcpy(run->s, s_new, sizeof s_new);
    memcpy(ad->f, f_new, sizeof f_new);
    run->t = last ? opt->t_final : ad->t_old + h;
    ++run->res.n_steps;
    ad->dense_ready = 0;
    ad->have_jac = 0;     /* ad->jac stays J(s_old) until the next RODAS4 attempt, for arrive() */
    m = dense_terms(method);
    /* Hairer's stiffness test of the explicit pairs: STIFF_STEPS in a row beyond the stability
     * boundary switch AUTO to RODAS4; CALM_STEPS within it reset the count */
    if (method != MP_(METHOD_RODAS4)) {
      if (h_lambda > (method == MP_(METHOD_DOP853) ? DP8_STIFF_RADIUS : DP5_STIFF_RADIUS)) {
        ad->calm_hits = 0;
        if (++ad->stiff_hits >= STIFF_STEPS) {
          ad->stiff_hits = 0;
          if (opt->method == MP_(METHOD_AUTO)) {
            ad->method = MP_(METHOD_RODAS4);
            ad->err_old = ERR_OLD_MIN;
          }
        }
      } else if (++ad->calm_hits >= CALM_STEPS) ad->stiff_hits = 0;
    }
    e = e_s = e_new;     /* the distance of the new state, from the step */
    if (!isfinite(e)) { finish(run, MP_(ERR_NONFINITE_RESULT)); break; }
    if (e < opt->e_stop) arrive(run, method, &m, 0, 1);
    else if (dip(run, method, &m, &lo, &hi)) arrive(run, method, &m, lo, hi);
    samples_of_step(run, method, &m);
    if (!run->res.finished && (run->res.arrived || run->t >= opt->t_final)) finish(run, MP_(OK));
  }
  if (!was_finished && run->res.finished && run->t_last_row != run->t) P_(i_put_sample)(run, run->t, run->s);
  run->res.t_end = run->t;
  run->res.e_end = P_(i_distance)(run->s);
  run->res.h_last = ad->h;
  return run->res.status;
}
