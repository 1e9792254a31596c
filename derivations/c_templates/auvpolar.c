/* @BANNER@ */
/* The plain C API of auvpolar.h over the CasADi kernels in auvpolar_kernels.c:
 * input checks, error codes, stack work arrays, and the fixed-step loop. */
#include <float.h>
#include <string.h>
#include "auvpolar.h"
#include "auvpolar_kernels.h"

/* Work arrays on the stack, sized at compile time; +1 keeps a zero size legal C. */
#define AUVK_CALL(fn, ...)                                         \
  do {                                                             \
    const casadi_real *arg_[fn##_SZ_ARG + 1] = {__VA_ARGS__};      \
    casadi_int iw_[fn##_SZ_IW + 1];                                \
    casadi_real w_[fn##_SZ_W + 1];                                 \
    rc_ = fn(arg_, res_, iw_, w_, 0);                              \
  } while (0)

static int all_finite(const auvpolar_real *a, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(a[i])) return 0;
  return 1;
}

static int check_params(const auvpolar_real p[6], const auvpolar_real k[5]) {
  int i;
  if (!p || !k) return AUVPOLAR_ERR_ARG;
  if (!all_finite(p, 6) || !all_finite(k, 5)) return AUVPOLAR_ERR_NONFINITE_INPUT;
  if (!(p[0] > 0) || !(p[1] > 0) || !(p[2] > 0)) return AUVPOLAR_ERR_MASS;
  for (i = 0; i < 5; ++i)
    if (!(k[i] > 0)) return AUVPOLAR_ERR_GAIN;
  return AUVPOLAR_OK;
}

static auvpolar_real distance(const auvpolar_real s[6]) {
  return sqrt(s[0] * s[0] + s[1] * s[1]);
}

static int is_polar(int law) {
  return law == AUVPOLAR_LAW_PAPER || law == AUVPOLAR_LAW_CORRECTED;
}

const char *auvpolar_strerror(int status) {
  switch (status) {
    case AUVPOLAR_OK: return "ok";
    case AUVPOLAR_ERR_NONFINITE_INPUT: return "an input is NaN or infinite";
    case AUVPOLAR_ERR_MASS: return "a mass (m_u, m_v, m_r) is not > 0";
    case AUVPOLAR_ERR_GAIN: return "a gain (k1..k5) is not > 0";
    case AUVPOLAR_ERR_STEP: return "a step or horizon is not > 0";
    case AUVPOLAR_ERR_E_SMALL: return "e is below AUVPOLAR_E_MIN: the polar laws divide by e";
    case AUVPOLAR_ERR_LAW: return "unknown law";
    case AUVPOLAR_ERR_NONFINITE_RESULT: return "the result is NaN or infinite";
    case AUVPOLAR_ERR_STIFF: return "the step is too large for the dynamics (step-doubling estimate)";
    case AUVPOLAR_ERR_ARG: return "a null pointer or too small an output buffer";
    default: return "unknown status";
  }
}

int auvpolar_to_polar(const auvpolar_real s[6], auvpolar_real pol[3]) {
  auvpolar_real out[3];
  casadi_real *res_[3];
  int rc_;
  if (!s || !pol) return AUVPOLAR_ERR_ARG;
  if (!all_finite(s, 6)) return AUVPOLAR_ERR_NONFINITE_INPUT;
  res_[0] = &out[0]; res_[1] = &out[1]; res_[2] = &out[2];
  AUVK_CALL(auvk_to_polar, s);
  if (rc_ || !all_finite(out, 3)) return AUVPOLAR_ERR_NONFINITE_RESULT;
  memcpy(pol, out, sizeof out);
  return AUVPOLAR_OK;
}

static int tau_polar(int law, const auvpolar_real xi[5], const auvpolar_real p[6], const auvpolar_real k[5],
                     auvpolar_real tau[3]) {
  auvpolar_real out[3];
  casadi_real *res_[1];
  int rc_ = check_params(p, k);
  if (rc_) return rc_;
  if (!xi || !tau) return AUVPOLAR_ERR_ARG;
  if (!all_finite(xi, 5)) return AUVPOLAR_ERR_NONFINITE_INPUT;
  if (!(xi[0] >= AUVPOLAR_E_MIN)) return AUVPOLAR_ERR_E_SMALL;
  res_[0] = out;
  if (law == AUVPOLAR_LAW_PAPER) AUVK_CALL(auvk_tau_paper, xi, p, k);
  else AUVK_CALL(auvk_tau_corrected, xi, p, k);
  if (rc_ || !all_finite(out, 3)) return AUVPOLAR_ERR_NONFINITE_RESULT;
  memcpy(tau, out, sizeof out);
  return AUVPOLAR_OK;
}

int auvpolar_tau_paper(const auvpolar_real xi[5], const auvpolar_real p[6], const auvpolar_real k[5], auvpolar_real tau[3]) {
  return tau_polar(AUVPOLAR_LAW_PAPER, xi, p, k, tau);
}

int auvpolar_tau_corrected(const auvpolar_real xi[5], const auvpolar_real p[6], const auvpolar_real k[5], auvpolar_real tau[3]) {
  return tau_polar(AUVPOLAR_LAW_CORRECTED, xi, p, k, tau);
}

int auvpolar_tau_cartesian(const auvpolar_real s[6], const auvpolar_real p[6], const auvpolar_real k[5],
                           auvpolar_real psi_d, auvpolar_real tau[3]) {
  auvpolar_real out[3];
  casadi_real *res_[1];
  int rc_ = check_params(p, k);
  if (rc_) return rc_;
  if (!s || !tau) return AUVPOLAR_ERR_ARG;
  if (!all_finite(s, 6) || !isfinite(psi_d)) return AUVPOLAR_ERR_NONFINITE_INPUT;
  res_[0] = out;
  AUVK_CALL(auvk_tau_cartesian, s, p, k, &psi_d);
  if (rc_ || !all_finite(out, 3)) return AUVPOLAR_ERR_NONFINITE_RESULT;
  memcpy(tau, out, sizeof out);
  return AUVPOLAR_OK;
}

int auvpolar_plant(const auvpolar_real s[6], const auvpolar_real tau[3], const auvpolar_real p[6], auvpolar_real s_dot[6]) {
  auvpolar_real out[6];
  casadi_real *res_[1];
  int rc_;
  if (!s || !tau || !p || !s_dot) return AUVPOLAR_ERR_ARG;
  if (!all_finite(s, 6) || !all_finite(tau, 3) || !all_finite(p, 6)) return AUVPOLAR_ERR_NONFINITE_INPUT;
  if (!(p[0] > 0) || !(p[1] > 0) || !(p[2] > 0)) return AUVPOLAR_ERR_MASS;
  res_[0] = out;
  AUVK_CALL(auvk_plant, s, tau, p);
  if (rc_ || !all_finite(out, 6)) return AUVPOLAR_ERR_NONFINITE_RESULT;
  memcpy(s_dot, out, sizeof out);
  return AUVPOLAR_OK;
}

/* One step into out, no checks: the callers have made them. */
static int step(int law, const auvpolar_real s[6], const auvpolar_real p[6], const auvpolar_real k[5],
                auvpolar_real psi_d, auvpolar_real dt, auvpolar_real out[6]) {
  casadi_real *res_[1];
  int rc_;
  res_[0] = out;
  switch (law) {
    case AUVPOLAR_LAW_PAPER: AUVK_CALL(auvk_rk4_step_paper, s, p, k, &dt); break;
    case AUVPOLAR_LAW_CORRECTED: AUVK_CALL(auvk_rk4_step_corrected, s, p, k, &dt); break;
    default: AUVK_CALL(auvk_rk4_step_cartesian, s, p, k, &psi_d, &dt); break;
  }
  if (rc_ || !all_finite(out, 6)) return AUVPOLAR_ERR_NONFINITE_RESULT;
  return AUVPOLAR_OK;
}

/* dt arrives as auvpolar_real, so a double step that rounds to 0 in a float build is refused. */
static int check_step_args(int law, const auvpolar_real s[6], const auvpolar_real p[6], const auvpolar_real k[5],
                           auvpolar_real psi_d, auvpolar_real dt) {
  int rc = check_params(p, k);
  if (rc) return rc;
  if (!s) return AUVPOLAR_ERR_ARG;
  if (law < AUVPOLAR_LAW_PAPER || law > AUVPOLAR_LAW_CARTESIAN) return AUVPOLAR_ERR_LAW;
  if (!all_finite(s, 6) || !isfinite(dt)) return AUVPOLAR_ERR_NONFINITE_INPUT;
  if (law == AUVPOLAR_LAW_CARTESIAN && !isfinite(psi_d)) return AUVPOLAR_ERR_NONFINITE_INPUT;
  if (!(dt > 0)) return AUVPOLAR_ERR_STEP;
  if (is_polar(law) && !(distance(s) >= AUVPOLAR_E_MIN)) return AUVPOLAR_ERR_E_SMALL;
  return AUVPOLAR_OK;
}

int auvpolar_rk4_step(int law, auvpolar_real s[6], const auvpolar_real p[6], const auvpolar_real k[5],
                      auvpolar_real psi_d, auvpolar_real dt) {
  auvpolar_real out[6];
  int rc = check_step_args(law, s, p, k, psi_d, dt);
  if (rc) return rc;
  rc = step(law, s, p, k, psi_d, dt, out);
  if (rc) return rc;
  memcpy(s, out, sizeof out);
  return AUVPOLAR_OK;
}

long auvpolar_max_samples(const auvpolar_sim_options *opt) {
  if (!opt || !(opt->sample_dt > 0) || !(opt->t_final > 0) || !isfinite(opt->t_final / opt->sample_dt)) return 0;
  return (long)(opt->t_final / opt->sample_dt) + 2;
}

/* Step-doubling: |one step - two half steps| * 16/15 estimates the error of the full step.
 * Each component is weighed against its own scale: positions against e, velocities against
 * |nu| + e, the heading against 1, so the estimate shrinks with the state near the target. */
double auvpolar_doubling_norm(const auvpolar_real full[6], const auvpolar_real two[6], double rtol) {
  double e = distance(full), vel = fabs(full[3]) + fabs(full[4]) + fabs(full[5]), worst = 0, sc, d;
  int i;
  for (i = 0; i < 6; ++i) {
    sc = i < 2 ? e : (i == 2 ? 1.0 : vel + e);
    d = fabs((double)full[i] - (double)two[i]) * 16.0 / 15.0 / (rtol * sc + DBL_MIN);
    if (!(d <= worst)) worst = d;
  }
  return worst;
}

static double doubling_error(int law, const auvpolar_real s[6], const auvpolar_real full[6], const auvpolar_real p[6],
                             const auvpolar_real k[5], auvpolar_real psi_d, auvpolar_real h, double rtol) {
  auvpolar_real half[6], two[6];
  if (step(law, s, p, k, psi_d, h / 2, half) || step(law, half, p, k, psi_d, h / 2, two)) return INFINITY;
  return auvpolar_doubling_norm(full, two, rtol);
}

static void put_sample(double *row, double t, const auvpolar_real s[6]) {
  int i;
  row[0] = t;
  for (i = 0; i < 6; ++i) row[1 + i] = (double)s[i];
}

int auvpolar_check_run(int law, const auvpolar_real s0[6], const auvpolar_real p[6], const auvpolar_real k[5],
                       auvpolar_real psi_d, const auvpolar_sim_options *opt) {
  int rc;
  if (!opt) return AUVPOLAR_ERR_ARG;
  rc = check_step_args(law, s0, p, k, psi_d, (auvpolar_real)opt->dt);
  if (rc) return rc;
  if (!isfinite(opt->t_final) || !isfinite(opt->e_stop) || !isfinite(opt->sample_dt) || !isfinite(opt->check_rtol))
    return AUVPOLAR_ERR_NONFINITE_INPUT;
  if (!(opt->t_final > 0) || !(opt->sample_dt > 0)) return AUVPOLAR_ERR_STEP;
  if (opt->t_final / opt->dt > AUVPOLAR_MAX_STEPS) return AUVPOLAR_ERR_STEP;   /* a run must end */
  if (opt->check_every < 0 || (opt->check_every > 0 && !(opt->check_rtol > 0))) return AUVPOLAR_ERR_ARG;
  if (is_polar(law) && !(opt->e_stop >= AUVPOLAR_E_MIN)) return AUVPOLAR_ERR_E_SMALL;
  return AUVPOLAR_OK;
}

int auvpolar_simulate(int law, const auvpolar_real s0[6], const auvpolar_real p[6], const auvpolar_real k[5],
                      auvpolar_real psi_d, const auvpolar_sim_options *opt,
                      double *samples, long max_samples, auvpolar_sim_result *res) {
  auvpolar_real s[6], next[6];
  auvpolar_sim_result out;
  double t = 0, h, last_t = 0, err;
  long n_step = 0, n_rows = 0, next_row = 1;
  int rc;
  if (!opt || !samples || !res) return AUVPOLAR_ERR_ARG;
  rc = auvpolar_check_run(law, s0, p, k, psi_d, opt);
  if (rc) return rc;
  if (max_samples < auvpolar_max_samples(opt)) return AUVPOLAR_ERR_ARG;

  memset(&out, 0, sizeof out);
  memcpy(s, s0, sizeof s);
  put_sample(samples, 0.0, s);
  n_rows = 1;
  for (;;) {
    if (distance(s) < opt->e_stop) { out.arrived = 1; break; }
    if (t >= opt->t_final) break;
    h = opt->dt;
    if (t + h > opt->t_final) h = opt->t_final - t;
    if (step(law, s, p, k, psi_d, (auvpolar_real)h, next)) { out.status = AUVPOLAR_ERR_NONFINITE_RESULT; break; }
    if (opt->check_every > 0 && n_step % opt->check_every == 0) {
      err = doubling_error(law, s, next, p, k, psi_d, (auvpolar_real)h, opt->check_rtol);
      if (!(err <= out.error_estimate)) out.error_estimate = err;
      if (!(err <= 1.0)) {
        out.status = AUVPOLAR_ERR_STIFF;
        out.dt_needed = isfinite(err) ? 0.9 * h * pow(err, -0.2) : h / 10;
        break;
      }
    }
    memcpy(s, next, sizeof s);
    ++n_step;
    t = (h < opt->dt) ? opt->t_final : n_step * opt->dt;
    if (t >= next_row * opt->sample_dt - 1e-9 * opt->dt) {
      put_sample(samples + 7 * n_rows, t, s);
      last_t = t;
      ++n_rows;
      while (next_row * opt->sample_dt <= t + 1e-9 * opt->dt) ++next_row;
    }
  }
  if (last_t != t) {
    put_sample(samples + 7 * n_rows, t, s);
    ++n_rows;
  }
  out.t_end = t;
  out.e_end = distance(s);
  out.n_steps = n_step;
  out.n_samples = n_rows;
  *res = out;
  return out.status;
}
