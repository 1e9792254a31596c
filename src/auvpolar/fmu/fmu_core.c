/* The FMU's model (fmu_core.h): the law of fmu_model.h behind value references, for both FMI APIs. */
#if FMU_NXC
/* A law with controller states x_c (export-fmu keeps these FMU_NXC blocks for such a law only): r[]
 * holds x = (s, x_c) from FMU_VR_S, x_c the outputs at FMU_VR_XC = FMU_VR_S + FMU_NS, their initial
 * values the fixed parameters at FMU_VR_XC0, copied into x_c when initialization ends.
 *   controller   tau is the law's at (s, x_c) and the inputs, when asked for; each doStep of h
 *                advances x_c by one RK4 step of h of x_c_dot(s, x_c) with s and the law's inputs
 *                held at their values at the step's start (a controller sampled at the communication
 *                step: tau from the inputs at the step's start, x_c carried over the step);
 *   closed loop  the library's RK4 of x = (s, x_c) (the run functions' width FMU_NX); no saturation
 *                limits (the c backend's truth plant does not run such a law). */
#endif
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include "fmu_core.h"
#include "fmu_model.h"

enum { SET_NEVER = 0, SET_ALWAYS = 1, SET_BEFORE_INIT = 2 };  /* FMU_SETTABLE: output, input/tunable, fixed */

void fmu_core_say(fmu_core *m, int level, const char *fmt, ...) {
  char msg[512];
  va_list ap;
  if (!m->log || (level == FMU_OK && !m->logging)) return;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  m->log(m->env, level, msg);
}

/* An error puts the instance in the error state: only reset, free and getters follow. */
static int fail(fmu_core *m, const char *fmt, const char *what, const char *why) {
  fmu_core_say(m, FMU_FAIL, fmt, what, why);
  m->state = FMU_ST_ERROR;
  return FMU_FAIL;
}

void fmu_core_start(fmu_core *m, fmu_log_fn log, void *env, int logging) {
  int i;
  for (i = 0; i < FMU_NR; ++i) m->r[i] = FMU_START[i];
  for (i = 0; i <= FMU_NB; ++i) m->b[i] = 0;
  for (i = 0; i <= FMU_NI; ++i) m->i[i] = FMU_START_INT[i];
  m->t = 0.0;
  m->n_steps = 0;
  m->tau_stale = 1;
  m->state = FMU_ST_INSTANTIATED;
  m->log = log;
  m->env = env;
  m->logging = logging;
}

int fmu_core_setup(fmu_core *m, double start_time) {
  if (m->state != FMU_ST_INSTANTIATED) return fail(m, "%s: %s", "setup", "only right after instantiation");
  if (!isfinite(start_time)) return fail(m, "%s: %s", "startTime", "must be finite");
  m->t = start_time;
  return 0;
}

int fmu_core_enter_init(fmu_core *m) {
  if (m->state != FMU_ST_INSTANTIATED) return fail(m, "%s: %s", "initialization", "only right after instantiation");
  m->state = FMU_ST_INITIALIZATION;
  return 0;
}

/* The saturation limits (tunable): each > 0, or INF for none, as the truth plant's check wants them. */
static int bad_limits(fmu_core *m) {
  int i;
  for (i = 0; i < FMU_NSAT; ++i)
    if (!(m->r[FMU_VR_TAU_MAX + i] > 0))
      return fail(m, "%s: %s", FMU_NAMES[FMU_VR_TAU_MAX + i], "must be > 0, or INF (no limit)");
  return 0;
}

/* The applied force: the law's clipped to [-tau_max, tau_max], as the truth plant's saturation clips it. */
static void saturate(const fmu_core *m, double tau[FMU_NTAU]) {
  int i;
  for (i = 0; i < FMU_NSAT; ++i) {
    double limit = m->r[FMU_VR_TAU_MAX + i];
    if (tau[i] > limit) tau[i] = limit;
    else if (tau[i] < -limit) tau[i] = -limit;
  }
}

/* tau of the law at the current state and inputs, saturated (into r[] only when the law accepts them). */
static int update_tau(fmu_core *m) {
  double tau[FMU_NTAU];
  int rc, i;
  if (!m->tau_stale) return 0;
  if (bad_limits(m)) return 1;
  rc = fmu_tau(m->r + FMU_VR_S, m->r + FMU_VR_P, m->r + FMU_VR_K, m->r + FMU_VR_IN, tau);
  if (rc != 0) return fail(m, "tau: %s (%s)", fmu_strerror(rc), "the law refused the state, inputs, parameters or gains");
  saturate(m, tau);
  for (i = 0; i < FMU_NTAU; ++i) m->r[FMU_VR_TAU + i] = tau[i];
  m->tau_stale = 0;
  return 0;
}

#if FMU_CLOSED_LOOP
/* The outputs that follow from the state: the chart's coordinates and the arrival flag. */
static int update_outputs(fmu_core *m) {
  int rc = fmu_chart(m->r + FMU_VR_S, m->r + FMU_VR_CHART);
  if (rc != 0) return fail(m, "%s: %s", "state", fmu_strerror(rc));
  if (fmu_distance(m->r + FMU_VR_S) < m->r[FMU_VR_E_STOP]) m->b[FMU_VB_ARRIVED] = 1;
  m->tau_stale = 1;
  return 0;
}
#endif

int fmu_core_exit_init(fmu_core *m) {
  if (m->state != FMU_ST_INITIALIZATION) return fail(m, "%s: %s", "initialization", "was not entered");
  if (bad_limits(m)) return 1;
#if FMU_NXC
  {
    int j;
    for (j = 0; j < FMU_NXC; ++j) {
      if (!isfinite(m->r[FMU_VR_XC0 + j])) return fail(m, "%s: %s", FMU_NAMES[FMU_VR_XC0 + j], "must be finite");
      m->r[FMU_VR_XC + j] = m->r[FMU_VR_XC0 + j];
    }
    m->tau_stale = 1;
  }
#endif
#if FMU_CLOSED_LOOP
  {
    double dt = m->r[FMU_VR_DT], e_stop = m->r[FMU_VR_E_STOP], rtol = m->r[FMU_VR_CHECK_RTOL];
    int i;
    if (!(dt > 0) || !isfinite(dt)) return fail(m, "%s: %s", "dt", "must be finite and > 0 (s)");
    if (!(e_stop >= 0) || !isfinite(e_stop)) return fail(m, "%s: %s", "e_stop", "must be finite and >= 0 (m)");
    if (FMU_SINGULAR && !(e_stop >= FMU_E_MIN))
      return fail(m, "%s: %s", "e_stop", "must be >= E_MIN of the library: the law divides by e");
    if (m->i[FMU_VI_CHECK_EVERY] < 0) return fail(m, "%s: %s", "check_every", "must be >= 0 (0: never)");
    if (m->i[FMU_VI_CHECK_EVERY] > 0 && !(rtol > 0 && isfinite(rtol)))
      return fail(m, "%s: %s", "check_rtol", "must be finite and > 0 when check_every > 0");
    m->n_steps = 0;
    for (i = 0; i < FMU_NS; ++i) m->r[FMU_VR_S + i] = m->r[FMU_VR_S0 + i];
    if (update_outputs(m)) return 1;
    if (update_tau(m)) return 1;   /* refuses bad parameters or gains before the first step */
  }
#endif
  m->state = FMU_ST_STEPPING;
  return 0;
}

int fmu_core_terminate(fmu_core *m) {
  if (m->state != FMU_ST_STEPPING && m->state != FMU_ST_ERROR) return fail(m, "%s: %s", "terminate", "not stepping");
  m->state = FMU_ST_TERMINATED;
  return 0;
}

static int bad_vrs(fmu_core *m, const unsigned *vr, size_t n, const void *values, unsigned limit) {
  size_t i;
  if (n == 0) return 0;
  if (!vr || !values) return fail(m, "%s: %s", "value references", "a null pointer");
  for (i = 0; i < n; ++i)
    if (vr[i] >= limit) {
      fmu_core_say(m, FMU_FAIL, "value reference %u: not a variable of this type (%u of them)", vr[i], limit);
      m->state = FMU_ST_ERROR;
      return 1;
    }
  return 0;
}

int fmu_core_get_real(fmu_core *m, const unsigned *vr, size_t n, double *value) {
  size_t i;
  if (bad_vrs(m, vr, n, value, FMU_NR)) return 1;
  for (i = 0; i < n; ++i)
    if (vr[i] >= FMU_VR_TAU && vr[i] < FMU_VR_TAU + FMU_NTAU && m->state != FMU_ST_INSTANTIATED) {
      if (update_tau(m)) return 1;
      break;
    }
  for (i = 0; i < n; ++i) value[i] = m->r[vr[i]];
  return 0;
}

int fmu_core_set_real(fmu_core *m, const unsigned *vr, size_t n, const double *value) {
  size_t i;
  if (bad_vrs(m, vr, n, value, FMU_NR)) return 1;
  for (i = 0; i < n; ++i) {
    int how = FMU_SETTABLE[vr[i]];
    if (how == SET_NEVER) return fail(m, "%s: %s", FMU_NAMES[vr[i]], "is calculated by the FMU and cannot be set");
    if (how == SET_BEFORE_INIT && m->state != FMU_ST_INSTANTIATED && m->state != FMU_ST_INITIALIZATION)
      return fail(m, "%s: %s", FMU_NAMES[vr[i]], "is fixed: set it before initialization");
  }
  for (i = 0; i < n; ++i) m->r[vr[i]] = value[i];
  if (n > 0) m->tau_stale = 1;
  return 0;
}

int fmu_core_get_int(fmu_core *m, const unsigned *vr, size_t n, int *value) {
  size_t i;
  if (bad_vrs(m, vr, n, value, FMU_NI)) return 1;
  for (i = 0; i < n; ++i) value[i] = m->i[vr[i]];
  return 0;
}

/* Every integer is a fixed parameter: set before initialization ends. */
int fmu_core_set_int(fmu_core *m, const unsigned *vr, size_t n, const int *value) {
  size_t i;
  if (bad_vrs(m, vr, n, value, FMU_NI)) return 1;
  if (n > 0 && m->state != FMU_ST_INSTANTIATED && m->state != FMU_ST_INITIALIZATION)
    return fail(m, "%s: %s", FMU_INT_NAMES[vr[0]], "is fixed: set it before initialization");
  for (i = 0; i < n; ++i) m->i[vr[i]] = value[i];
  return 0;
}

int fmu_core_get_bool(fmu_core *m, const unsigned *vr, size_t n, int *value) {
  size_t i;
  if (bad_vrs(m, vr, n, value, FMU_NB)) return 1;
  for (i = 0; i < n; ++i) value[i] = m->b[vr[i]];
  return 0;
}

/* The only boolean is an output. */
int fmu_core_set_bool(fmu_core *m, const unsigned *vr, size_t n) {
  if (bad_vrs(m, vr, n, vr, FMU_NB)) return 1;
  if (n > 0) return fail(m, "%s: %s", "arrived", "is calculated by the FMU and cannot be set");
  return 0;
}

#if FMU_CLOSED_LOOP
/* floor(h / dt) whole steps, as the library's schedule counts them (auvpolar_schedule_of): the
 * largest n with n dt <= h as rounded; q is off by an ulp at most, so at most one move each way. */
static long whole_steps(double h, double dt) {
  long n = (long)(h / dt);
  int i;
  for (i = 0; i < 2 && n > 0 && (double)n * dt > h; ++i) --n;
  for (i = 0; i < 2 && (double)(n + 1) * dt <= h; ++i) ++n;
  return n;
}

/* the clip patterns' width: one per limit, and one unused entry when there is none (no empty array) */
#define FMU_NPAT (FMU_NSAT > 0 ? FMU_NSAT : 1)

/* -1, 0 or +1: the applied force at its lower limit, inside, or at its upper limit (the truth
 * plant's at_limit, derivations/c/runtime/truth.c). */
static int at_limit(double applied, double limit) {
  return applied >= limit ? 1 : applied <= -limit ? -1 : 0;
}

/* One RK4 step of the law in every stage with the applied force saturated: the truth plant's
 * continuous control (f_c = 0) with nothing but saturation, its arithmetic term for term. The
 * stages' clip patterns go to pattern when it is given. */
static int saturated_rk4(const fmu_core *m, double *s, double h, int pattern[4][FMU_NPAT]) {
  static const double C[4] = {0.0, 0.5, 0.5, 1.0};
  double kk[4][FMU_NS], xs[FMU_NS], tau[FMU_NTAU];
  const double *p = m->r + FMU_VR_P, *k = m->r + FMU_VR_K, *in = m->r + FMU_VR_IN;
  int st, i, rc;
  for (st = 0; st < 4; ++st) {
    for (i = 0; i < FMU_NS; ++i) xs[i] = st == 0 ? s[i] : s[i] + (C[st] * h) * kk[st - 1][i];
    rc = fmu_tau(xs, p, k, in, tau);
    if (rc != 0) return rc;
    saturate(m, tau);
    if (pattern)
      for (i = 0; i < FMU_NSAT; ++i) pattern[st][i] = at_limit(tau[i], m->r[FMU_VR_TAU_MAX + i]);
    rc = fmu_plant(xs, tau, p, kk[st]);
    if (rc != 0) return rc;
  }
  for (i = 0; i < FMU_NS; ++i) xs[i] = s[i] + h / 6 * (kk[0][i] + 2 * kk[1][i] + 2 * kk[2][i] + kk[3][i]);
  for (i = 0; i < FMU_NS; ++i)
    if (!isfinite(xs[i])) return FMU_ERR_NONFINITE;
  for (i = 0; i < FMU_NS; ++i) s[i] = xs[i];
  return 0;
}

/* One step: the library's RK4 of the closed loop (auvpolar_rk4_step, the c backend's ideal plant),
 * or the saturated one when a limit is set (the c backend's truth plant). pattern, when given, gets
 * the stages' clip patterns (all 0 without a limit). */
static int step(const fmu_core *m, double *s, double h, int pattern[4][FMU_NPAT]) {
  int i;
  for (i = 0; i < FMU_NSAT; ++i)
    if (isfinite(m->r[FMU_VR_TAU_MAX + i])) return saturated_rk4(m, s, h, pattern);
  if (pattern) memset(pattern, 0, 4 * sizeof pattern[0]);
  return fmu_step(s, m->r + FMU_VR_P, m->r + FMU_VR_K, m->r + FMU_VR_IN, h);
}

/* 1 when a force crosses its limit inside the checked step: the clip pattern of one of the 12
 * stages (the step's 4 and its halves' 8) differs from the first's. The step-doubling estimate then
 * measures the kink, not the step's error, and the step is accepted, as the truth plant's kinked. */
static int kinked(int pattern[3][4][FMU_NPAT]) {
  int st, i;
  for (i = 0; i < FMU_NSAT; ++i)
    for (st = 1; st < 12; ++st)
      if (pattern[st / 4][st % 4][i] != pattern[0][0][i]) return 1;
  return 0;
}

/* The c backend's accuracy check (auvpolar_run_advance): one step against two half steps every
 * check_every steps; above check_rtol the step is refused and the state stays the last accepted. */
static int doubling_check(fmu_core *m, double t, double h) {
#if FMU_NXC
  double full[FMU_NX], two[FMU_NX], err;   /* x = (s, x_c); the norm weighs s, as the library's does */
  int i;
  for (i = 0; i < FMU_NX; ++i) full[i] = two[i] = m->r[FMU_VR_S + i];
#else
  double full[FMU_NS], two[FMU_NS], err;
  int i;
  for (i = 0; i < FMU_NS; ++i) full[i] = two[i] = m->r[FMU_VR_S + i];
#endif
  int pattern[3][4][FMU_NPAT];
  if (step(m, full, h, pattern[0]) || step(m, two, h / 2, pattern[1]) || step(m, two, h / 2, pattern[2]))
    err = INFINITY;
  else
    err = fmu_doubling_norm(full, two, m->r[FMU_VR_CHECK_RTOL]);
  if (err <= 1.0 || (isfinite(err) && kinked(pattern))) return 0;
  fmu_core_say(m, FMU_FAIL, "dt = %g s is too large for the dynamics at t = %.9g s, e = %g m: step-doubling error %g x "
               "check_rtol; use a smaller dt", m->r[FMU_VR_DT], t, fmu_distance(m->r + FMU_VR_S), err);
  m->state = FMU_ST_ERROR;
  return 1;
}

static int integrate(fmu_core *m, double t0, double h) {
  double *s = m->r + FMU_VR_S, dt = m->r[FMU_VR_DT];
  long n, i;
  int rc;
  if (bad_limits(m)) return 1;
  /* the work of one doStep is bounded: more steps than FMU_MAX_STEPS_PER_DO_STEP are refused before
   * the first (fmi Discard, the state untouched), so a tiny dt under a long step cannot hang the master */
  n = h / dt <= (double)FMU_MAX_STEPS_PER_DO_STEP + 1.0 ? whole_steps(h, dt) : FMU_MAX_STEPS_PER_DO_STEP + 1;
  if (n + (h - (double)n * dt > 0 ? 1 : 0) > FMU_MAX_STEPS_PER_DO_STEP) {   /* the whole steps and the short one */
    fmu_core_say(m, FMU_DISCARD, "communicationStepSize = %g s is %.3g steps of dt = %g s, more than the %ld one "
                 "doStep may take: use a communication step of at most %g s", h, h / dt, dt,
                 (long)FMU_MAX_STEPS_PER_DO_STEP, (double)FMU_MAX_STEPS_PER_DO_STEP * dt);
    return FMU_DISCARD;
  }
  /* the bound is the integer n + 1, fixed before the first step */
  for (i = 0; i <= n; ++i) {
    double h_i = i < n ? dt : h - (double)n * dt;
    if (m->b[FMU_VB_ARRIVED] || !(h_i > 0)) break;
    if (fmu_distance(s) < m->r[FMU_VR_E_STOP]) {   /* the c backend's stop: e < e_stop ends the run */
      m->b[FMU_VB_ARRIVED] = 1;
      break;
    }
    if (m->i[FMU_VI_CHECK_EVERY] > 0 && m->n_steps % m->i[FMU_VI_CHECK_EVERY] == 0 &&
        doubling_check(m, t0 + (double)i * dt, h_i))
      return 1;
    rc = step(m, s, h_i, NULL);
    if (rc != 0) return fail(m, "RK4 step: %s (%s)", fmu_strerror(rc), "state, inputs, parameters, gains or dt");
    ++m->n_steps;
  }
  return update_outputs(m);
}
#endif

#if FMU_NXC
#if !FMU_CLOSED_LOOP
/* The controller's states over one communication step h: one RK4 step of x_c' = x_c_dot(s, x_c),
 * s and the law's inputs held at their values at the step's start (fmu_tau read them there). */
static int advance_xc(fmu_core *m, double h) {
  static const double C[4] = {0.0, 0.5, 0.5, 1.0};
  double x[FMU_NX], kk[4][FMU_NXC], next[FMU_NXC];
  const double *p = m->r + FMU_VR_P, *k = m->r + FMU_VR_K, *in = m->r + FMU_VR_IN, *xc = m->r + FMU_VR_XC;
  int st, j, rc;
  for (j = 0; j < FMU_NS; ++j) x[j] = m->r[FMU_VR_S + j];
  for (st = 0; st < 4; ++st) {
    for (j = 0; j < FMU_NXC; ++j) x[FMU_NS + j] = st == 0 ? xc[j] : xc[j] + (C[st] * h) * kk[st - 1][j];
    rc = fmu_xc_dot(x, p, k, in, kk[st]);
    if (rc != 0)
      return fail(m, "x_c_dot: %s (%s)", fmu_strerror(rc), "the law refused the state, inputs, parameters or gains");
  }
  for (j = 0; j < FMU_NXC; ++j) next[j] = xc[j] + h / 6 * (kk[0][j] + 2 * kk[1][j] + 2 * kk[2][j] + kk[3][j]);
  for (j = 0; j < FMU_NXC; ++j)
    if (!isfinite(next[j])) return fail(m, "%s: %s", FMU_NAMES[FMU_VR_XC + j], "not finite after the step");
  for (j = 0; j < FMU_NXC; ++j) m->r[FMU_VR_XC + j] = next[j];
  m->tau_stale = 1;
  return 0;
}

#endif
#endif
int fmu_core_do_step(fmu_core *m, double t, double h) {
  if (m->state != FMU_ST_STEPPING) return fail(m, "%s: %s", "doStep", "only after initialization");
  if (!(h >= 0) || !isfinite(h) || !isfinite(t))
    return fail(m, "%s: %s", "communicationStepSize", "must be finite and >= 0");
#if FMU_CLOSED_LOOP
  if (h > 0) {
    int rc = integrate(m, t, h);
    if (rc != FMU_OK) return rc;
  }
#endif
#if FMU_NXC
#if !FMU_CLOSED_LOOP
  if (h > 0 && advance_xc(m, h)) return FMU_FAIL;
#endif
#endif
  m->t = t + h;
  return FMU_OK;
}
