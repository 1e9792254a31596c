/* libFuzzer target over every function of generated/c/auvpolar.h (issue 8, "Fuzzing that stays"; the
 * adaptive methods, the RK4 batch's max_steps and the truth plant since issue 21).
 *
 * Input layout (tests/fuzz/seeds.py writes the same layout; keep the two in step):
 *   byte 0   which function (FN_* below, modulo FN_COUNT)
 *   byte 1   null mask: when bit 7 is set, bit i makes the i-th pointer argument NULL
 *   then the function's arguments in the order of the header, each read by one reader:
 *     real:  a tag byte, tag % 5 = 0: 8 raw bytes (double, little endian)  1: special[next byte]
 *            2: int16 / 256  3: +-(1 + m/256) * 2^(4 * int8), 0 and inf included  4: 4 raw bytes (float)
 *     int:   a tag byte, tag % 4 = 0: 4 raw bytes (int32)  1: a byte 0..255  2: special_int[next byte]  3: int8
 *     byte:  one byte
 *   Bytes past the end read as 0 (so a short input is a valid input).
 *
 * Every property violated aborts with "PROPERTY VIOLATED" and the decoded arguments, so libFuzzer
 * reports it as a crash; the sanitizers abort on their own findings; libFuzzer's -timeout is the
 * watchdog for "every call returns". Runs are capped (STEP_CAP steps, ROW_CAP rows) by choosing dt
 * and sample_dt relative to t_final, so a correct library answers each input in milliseconds.
 */
#include <float.h>
#include <limits.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include "auvpolar.h"
#include "fuzz_spec.h"   /* one tau wrapper per law, from spec.json (spec_header.py) */

#ifdef AUVPOLAR_SINGLE
#define BUILD "float"
#define REAL_MAX FLT_MAX
#define REAL_EPS FLT_EPSILON
#define REAL_TRUE_MIN 1.40129846e-45f
#else
#define BUILD "double"
#define REAL_MAX DBL_MAX
#define REAL_EPS DBL_EPSILON
#define REAL_TRUE_MIN 4.9406564584124654e-324
#endif

#define STEP_CAP 2048.0   /* RK4 steps per trajectory at most (dt is raised to t_final / STEP_CAP) */
#define ROW_CAP 4096L     /* sample rows at most (sample_dt is raised to fit) */
#define GUARD_ROWS 4      /* canary rows after every sample buffer */
#define BATCH_MAX 3       /* trajectories of an ordinary batch input; BLOCK + 1 on request */
#define CANARY 0xA5
#define ATTEMPT_CAP 2048L /* adaptive step attempts at most (max_steps 0 or above it is lowered to it) */
#define VC_CAP 4096L      /* truth_vc's step count at most (it loops over the steps) */
#define PI 3.14159265358979323846

/* One slot per function of the header; the per-law tau functions take NLAWS slots from FN_TAU0,
 * in the laws' enum order (FUZZ_LAWS of fuzz_spec.h). */
enum { FN_STRERROR, FN_TO_POLAR, FN_TAU0, FN_PLANT = FN_TAU0 + AUVPOLAR_NLAWS, FN_RK4_STEP,
       FN_MAX_SAMPLES, FN_SIMULATE, FN_CHECK_RUN, FN_DOUBLING_NORM, FN_SIMULATE_BATCH, FN_SCHEDULE_OF, FN_RUN,
       FN_RUN_SIZE, FN_SIMULATE_ADAPTIVE, FN_SIMULATE_BATCH_LIMITED, FN_TRUTH, FN_TRUTH_NOISE, FN_TRUTH_VC, FN_COUNT };
static const char *const FN_NAME[FN_COUNT - FN_PLANT] = {
  "auvpolar_plant", "auvpolar_rk4_step", "auvpolar_max_samples",
  "auvpolar_simulate", "auvpolar_check_run", "auvpolar_doubling_norm", "auvpolar_simulate_batch",
  "auvpolar_schedule_of", "auvpolar_run_start/auvpolar_run_advance", "auvpolar_run_size",
  "auvpolar_simulate (adaptive options)", "auvpolar_simulate_batch (max_steps)", "auvpolar_truth_simulate",
  "auvpolar_truth_noise", "auvpolar_truth_vc"};

static const char *fn_name(int fn) {
  if (fn == FN_STRERROR) return "auvpolar_strerror";
  if (fn == FN_TO_POLAR) return "auvpolar_to_polar";
  if (fn < FN_PLANT) return FUZZ_LAWS[fn - FN_TAU0].name;
  return FN_NAME[fn - FN_PLANT];
}

/* The bound of a law's input i in this build (INFINITY when it has none). */
static double input_bound(int law, int i) {
#ifdef AUVPOLAR_SINGLE
  return FUZZ_LAWS[law].bound_single[i];
#else
  return FUZZ_LAWS[law].bound[i];
#endif
}

/* ---- decoding ---- */

typedef struct {
  const uint8_t *data;
  size_t size, pos;
  unsigned nulls;   /* pointer-null mask of this input */
  int next_ptr;     /* index of the next pointer argument */
} reader;

/* The decoded arguments, printed with a violation. */
static char trace[4096];
static size_t trace_len;

static void note(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static void note(const char *fmt, ...) {
  va_list ap;
  int n;
  if (trace_len >= sizeof trace - 1) return;
  va_start(ap, fmt);
  n = vsnprintf(trace + trace_len, sizeof trace - trace_len, fmt, ap);
  va_end(ap);
  if (n > 0) trace_len += (size_t)n < sizeof trace - trace_len ? (size_t)n : sizeof trace - trace_len - 1;
}

static const char *current_fn = "";

#define REQUIRE(cond, ...)                                                              \
  do {                                                                                  \
    if (!(cond)) {                                                                      \
      fprintf(stderr, "PROPERTY VIOLATED (%s build) in %s: ", BUILD, current_fn);       \
      fprintf(stderr, __VA_ARGS__);                                                     \
      fprintf(stderr, "\n  condition: %s\n  arguments: %s\n", #cond, trace);            \
      abort();                                                                          \
    }                                                                                   \
  } while (0)

static uint8_t u8(reader *r) { return r->pos < r->size ? r->data[r->pos++] : 0; }

static void raw(reader *r, void *out, size_t n) {
  uint8_t *o = out;
  size_t i;
  for (i = 0; i < n; ++i) o[i] = u8(r);
}

static const double SPECIAL[] = {
  0.0, -0.0, 1.0, -1.0, NAN, INFINITY, -INFINITY, DBL_MIN, 4.9406564584124654e-324, DBL_MAX, -DBL_MAX,
  FLT_MIN, FLT_MAX, 1e-300, 1e300, 1e160, -1e160, 1e154, 3.141592653589793, -3.141592653589793,
  AUVPOLAR_E_MIN, 1e-3, 1e-2, 1e9, 1e19, 2147483647.0, 2147483648.0, 4294967296.0, 9.3e18, 0.5, 2.0, 30.0};
#define N_SPECIAL (sizeof SPECIAL / sizeof SPECIAL[0])

static double real_d(reader *r, const char *name) {
  uint8_t tag = u8(r), m;
  int8_t ex;
  int16_t i16;
  float f;
  double v = 0;
  switch (tag % 5) {
    case 0: raw(r, &v, sizeof v); break;
    case 1: v = SPECIAL[u8(r) % N_SPECIAL]; break;
    case 2: raw(r, &i16, sizeof i16); v = i16 / 256.0; break;
    case 3: m = u8(r); ex = (int8_t)u8(r); v = ldexp(1.0 + m / 256.0, 4 * ex); if (tag & 0x80) v = -v; break;
    default: raw(r, &f, sizeof f); v = f; break;
  }
  note("%s=%.17g ", name, v);
  return v;
}

static auvpolar_real real(reader *r, const char *name) { return (auvpolar_real)real_d(r, name); }

static void reals(reader *r, auvpolar_real *out, int n, const char *name) {
  char label[32];
  int i;
  for (i = 0; i < n; ++i) {
    snprintf(label, sizeof label, "%s[%d]", name, i);
    out[i] = real(r, label);
  }
}

static const int SPECIAL_INT[] = {0, 1, -1, 10, 2, INT_MAX, INT_MIN, INT_MAX - 1, 1 << 30, 1000};
#define N_SPECIAL_INT (sizeof SPECIAL_INT / sizeof SPECIAL_INT[0])

static int int_arg(reader *r, const char *name) {
  uint8_t tag = u8(r);
  int32_t v = 0;
  switch (tag % 4) {
    case 0: raw(r, &v, sizeof v); break;
    case 1: v = u8(r); break;
    case 2: v = SPECIAL_INT[u8(r) % N_SPECIAL_INT]; break;
    default: v = (int8_t)u8(r); break;
  }
  note("%s=%d ", name, (int)v);
  return (int)v;
}

/* Mostly a valid law; now and then any int. */
static int law_arg(reader *r) {
  uint8_t b = u8(r);
  int law = b < 240 ? b % AUVPOLAR_NLAWS : (int)b - 244;
  note("law=%d ", law);
  return law;
}

/* The pointer to pass for the next pointer argument: p, or NULL when the input says so. */
static void *ptr(reader *r, void *p) {
  int i = r->next_ptr++;
  if ((r->nulls & 0x80) && (r->nulls & (1u << (i % 7)))) { note("ptr%d=NULL ", i); return NULL; }
  return p;
}

/* The arguments every per-law call starts with, in the byte order the seeds encode:
 * law, the state (named as the function names it), p, k (the largest law's length), in. */
static int law_args(reader *r, auvpolar_real *s, const char *s_name, auvpolar_real *p, auvpolar_real *k,
                    auvpolar_real *in) {
  int law = law_arg(r);
  reals(r, s, AUVPOLAR_NS, s_name);
  reals(r, p, AUVPOLAR_NP, "p");
  reals(r, k, AUVPOLAR_NK_MAX, "k");
  reals(r, in, AUVPOLAR_NIN_MAX, "in");
  return law;
}

static void reals_d(reader *r, double *out, int n, const char *name) {
  char label[32];
  int i;
  for (i = 0; i < n; ++i) {
    snprintf(label, sizeof label, "%s[%d]", name, i);
    out[i] = real_d(r, label);
  }
}

static void options(reader *r, auvpolar_sim_options *o) {
  memset(o, 0, sizeof *o);
  o->t_final = real_d(r, "t_final");
  o->dt = real_d(r, "dt");
  o->e_stop = real_d(r, "e_stop");
  o->sample_dt = real_d(r, "sample_dt");
  o->check_every = int_arg(r, "check_every");
  o->check_rtol = real_d(r, "check_rtol");
}

/* ---- checks ---- */

static int finite_all(const auvpolar_real *a, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(a[i])) return 0;
  return 1;
}

static int is_canary(const void *p, size_t n) {
  const uint8_t *b = p;
  size_t i;
  for (i = 0; i < n; ++i)
    if (b[i] != CANARY) return 0;
  return 1;
}

static int near_distance_finite(double got, long double ref) {
  return fabsl(got - ref) <= 4 * REAL_EPS * ref + 4 * REAL_TRUE_MIN;
}

/* |got - ref| within 4 ulps of ref, subnormals included; a ref beyond the real type gives inf
 * (or, rounded within those ulps, the largest real). */
static int near_distance(double got, long double ref) {
  if (isinf((auvpolar_real)ref)) return got > 0 && (isinf(got) || near_distance_finite(got, REAL_MAX));
  return near_distance_finite(got, ref);
}

/* A status the library names (auvpolar_strerror knows it). */
static int known_status(int rc) {
  return strcmp(auvpolar_strerror(rc), auvpolar_strerror(INT_MIN)) != 0;
}

/* The statuses a run ends with (the result and the samples are written); anything else is an error. */
static int run_status(int rc) {
  return rc == AUVPOLAR_OK || rc == AUVPOLAR_ERR_STIFF || rc == AUVPOLAR_ERR_NONFINITE_RESULT ||
         rc == AUVPOLAR_ERR_UNDERFLOW || rc == AUVPOLAR_ERR_MAX_STEPS_RUN || rc == AUVPOLAR_ERR_RUNAWAY;
}

/* An output call: canary-filled out, then on error untouched, on OK finite. */
static void check_out(int rc, const auvpolar_real *out, int n, int out_given) {
  REQUIRE(known_status(rc), "returned an unnamed status %d", rc);
  if (!out_given) { REQUIRE(rc != AUVPOLAR_OK, "returned OK with a NULL output"); return; }
  if (rc != AUVPOLAR_OK) REQUIRE(is_canary(out, n * sizeof *out), "status %d but the output was written", rc);
  else REQUIRE(finite_all(out, n), "AUVPOLAR_OK with a non-finite output");
}

static void fuzz_to_polar(reader *r) {
  auvpolar_real s[6], pol[3];
  int rc;
  reals(r, s, 6, "s");
  memset(pol, CANARY, sizeof pol);
  {
    const auvpolar_real *sp = ptr(r, s);
    auvpolar_real *pp = ptr(r, pol);
    rc = auvpolar_to_polar(sp, pp);
    check_out(rc, pol, 3, pp != NULL);
    if (!sp || !pp) return;
  }
  /* finite s whose distance is representable (|x|, |y| <= REAL_MAX / 2) has polar coordinates */
  if (finite_all(s, 6) && fabs((double)s[0]) <= REAL_MAX / 2 && fabs((double)s[1]) <= REAL_MAX / 2)
    REQUIRE(rc == AUVPOLAR_OK, "refused finite s with a representable distance (status %d)", rc);
  if (rc == AUVPOLAR_OK) {
    long double ref = hypotl(s[0], s[1]);
    REQUIRE(pol[0] >= 0 && near_distance(pol[0], ref), "e = %.17g, hypot(x, y) = %.17Lg", (double)pol[0], ref);
    REQUIRE(pol[2] > -(auvpolar_real)PI && pol[2] <= (auvpolar_real)PI, "phi = %.17g outside (-pi, pi]", (double)pol[2]);
    REQUIRE(pol[1] >= -(auvpolar_real)PI && pol[1] <= (auvpolar_real)PI, "theta = %.17g outside [-pi, pi]", (double)pol[1]);
  }
}

/* A law's input beyond its bound is never accepted. */
static void require_inputs_in_bounds(int law, const auvpolar_real *in) {
  int i;
  if (law < 0 || law >= AUVPOLAR_NLAWS) return;
  for (i = 0; i < FUZZ_LAWS[law].n_in; ++i)
    REQUIRE(fabs((double)in[i]) <= input_bound(law, i), "accepted input %d = %g beyond its bound", i, (double)in[i]);
}

/* The tau function of law `law`, with its own x, k and input counts (from the manifest). */
static void fuzz_tau(reader *r, int law) {
  const fuzz_law *L = &FUZZ_LAWS[law];
  auvpolar_real x[2 * AUVPOLAR_NS], p[AUVPOLAR_NP], k[AUVPOLAR_NK_MAX + 1], in[AUVPOLAR_NIN_MAX + 1];
  auvpolar_real tau[AUVPOLAR_NTAU];
  int rc;
  reals(r, x, L->n_xi, "x");
  reals(r, p, AUVPOLAR_NP, "p");
  reals(r, k, L->n_k, "k");
  reals(r, in, L->n_in, "in");
  memset(tau, CANARY, sizeof tau);
  {
    const auvpolar_real *xp = ptr(r, x), *pp = ptr(r, p), *kp = ptr(r, k);
    auvpolar_real *tp = ptr(r, tau);
    rc = L->tau(xp, pp, kp, in, tp);
    check_out(rc, tau, AUVPOLAR_NTAU, tp != NULL);
  }
  if (rc == AUVPOLAR_OK) require_inputs_in_bounds(law, in);
}

static void fuzz_plant(reader *r) {
  auvpolar_real s[6], tau[3], p[6], sd[6];
  int rc;
  reals(r, s, 6, "s");
  reals(r, tau, 3, "tau");
  reals(r, p, 6, "p");
  memset(sd, CANARY, sizeof sd);
  {
    const auvpolar_real *a = ptr(r, s), *b = ptr(r, tau), *c = ptr(r, p);
    auvpolar_real *o = ptr(r, sd);
    rc = auvpolar_plant(a, b, c, o);
    check_out(rc, sd, 6, o != NULL);
  }
}

static void fuzz_rk4_step(reader *r) {
  auvpolar_real s[AUVPOLAR_NS], before[AUVPOLAR_NS], p[AUVPOLAR_NP], k[AUVPOLAR_NK_MAX], in[AUVPOLAR_NIN_MAX + 1], dt;
  int law, rc;
  law = law_args(r, s, "s", p, k, in);
  dt = real(r, "dt");
  memcpy(before, s, sizeof s);
  {
    auvpolar_real *sp = ptr(r, s);
    const auvpolar_real *pp = ptr(r, p), *kp = ptr(r, k);
    rc = auvpolar_rk4_step(law, sp, pp, kp, in, dt);
    REQUIRE(known_status(rc), "returned an unnamed status %d", rc);
    if (!sp) { REQUIRE(rc != AUVPOLAR_OK, "OK with s NULL"); return; }
  }
  if (rc != AUVPOLAR_OK) REQUIRE(memcmp(s, before, sizeof s) == 0, "status %d but s was changed", rc);
  else REQUIRE(finite_all(s, 6), "AUVPOLAR_OK with a non-finite state");
}

static void fuzz_max_samples(reader *r) {
  auvpolar_sim_options o;
  long n;
  options(r, &o);
  n = auvpolar_max_samples(ptr(r, &o));
  REQUIRE(n >= 0, "returned %ld rows", n);
}

static void fuzz_check_run(reader *r) {
  auvpolar_real s0[AUVPOLAR_NS], p[AUVPOLAR_NP], k[AUVPOLAR_NK_MAX], in[AUVPOLAR_NIN_MAX + 1];
  auvpolar_sim_options o;
  int law, rc;
  law = law_args(r, s0, "s0", p, k, in);
  options(r, &o);
  {
    const auvpolar_real *a = ptr(r, s0), *b = ptr(r, p), *c = ptr(r, k);
    const auvpolar_sim_options *op = ptr(r, &o);
    rc = auvpolar_check_run(law, a, b, c, in, op);
    REQUIRE(known_status(rc), "returned an unnamed status %d", rc);
    if (!a || !b || !c || !op) { REQUIRE(rc != AUVPOLAR_OK, "OK with a NULL argument"); return; }
  }
  if (rc == AUVPOLAR_OK) {
    long n = auvpolar_max_samples(&o);
    REQUIRE(n >= 1, "accepted options whose auvpolar_max_samples is %ld (no room for the first row)", n);
    REQUIRE(o.t_final / o.dt <= AUVPOLAR_MAX_STEPS, "accepted t_final/dt = %g steps", o.t_final / o.dt);
    REQUIRE(o.dt <= o.t_final, "accepted dt %g > t_final %g", o.dt, o.t_final);
    REQUIRE(o.t_final / o.sample_dt <= AUVPOLAR_MAX_ROWS, "accepted t_final/sample_dt = %g rows", o.t_final / o.sample_dt);
    require_inputs_in_bounds(law, in);
  }
}

static void fuzz_doubling_norm(reader *r) {
  auvpolar_real full[6], two[6];
  double rtol, v;
  reals(r, full, 6, "full");
  reals(r, two, 6, "two");
  rtol = real_d(r, "rtol");
  v = auvpolar_doubling_norm(full, two, rtol);
  if (!(rtol > 0)) return;   /* the header gives no meaning to a tolerance <= 0 */
  /* a NaN or an infinity in a state must never pass a tolerance check (v <= 1); an infinite
   * tolerance may pass anything */
  if (!finite_all(full, 6) || !finite_all(two, 6))
    REQUIRE(!(v <= 1.0), "non-finite input estimated %.17g (passes the check)", v);
  else if (rtol <= 1) {   /* a relative tolerance; above 1 rtol * scale may overflow */
    REQUIRE(v >= 0 && !isnan(v), "estimate %.17g", v);
    if (memcmp(full, two, sizeof full) == 0) REQUIRE(v == 0, "equal states estimated %.17g", v);
  }
}

/* Raise dt and sample_dt so a run takes at most STEP_CAP steps and ROW_CAP rows; the raw options
 * that would be refused stay as they are (their refusal is what is tested). */
static void cap_work(auvpolar_sim_options *o, double step_cap) {
  if (o->t_final > 0 && o->dt > 0 && isfinite(o->t_final) && o->t_final / o->dt > step_cap) {
    o->dt = o->t_final / step_cap;
    note("[dt capped to %.17g] ", o->dt);
  }
  if (auvpolar_max_samples(o) > ROW_CAP) {
    o->sample_dt = o->t_final / (double)(ROW_CAP - 8);
    note("[sample_dt capped to %.17g] ", o->sample_dt);
  }
}

typedef struct {
  int rc;
  auvpolar_sim_result res;
  double last[7];   /* the last row written */
} run_outcome;

/* One auvpolar_simulate with a buffer of `rows` rows plus canary rows after it, all properties
 * checked; returns what the batch is compared with. */
static run_outcome simulate_checked(int law, const auvpolar_real *s0, const auvpolar_real *p, const auvpolar_real *k,
                                    const auvpolar_real *in, const auvpolar_sim_options *o, long rows, int null_res,
                                    int null_samples, double *rows_out) {
  run_outcome out;
  long alloc = (rows > 0 ? rows : 0) + GUARD_ROWS, i;
  double *buf = malloc((size_t)alloc * 7 * sizeof(double));
  int checked;
  auvpolar_sim_result res;
  memset(&out, 0, sizeof out);
  if (!buf) abort();
  memset(buf, CANARY, (size_t)alloc * 7 * sizeof(double));
  memset(&res, CANARY, sizeof res);
  checked = o ? auvpolar_check_run(law, s0, p, k, in, o) : AUVPOLAR_ERR_ARG;
  out.rc = auvpolar_simulate(law, s0, p, k, in, o, null_samples ? NULL : buf, rows, null_res ? NULL : &res);
  REQUIRE(known_status(out.rc), "returned an unnamed status %d", out.rc);
  REQUIRE(is_canary(buf + 7 * (rows > 0 ? rows : 0), GUARD_ROWS * 7 * sizeof(double)),
          "wrote past the %ld rows it was given (status %d)", rows, out.rc);
  if (checked || null_res || null_samples) REQUIRE(!run_status(out.rc), "ran (status %d) although check_run says %d", out.rc, checked);
  if (!run_status(out.rc)) {
    REQUIRE(is_canary(buf, (size_t)alloc * 7 * sizeof(double)), "error %d but samples were written", out.rc);
    REQUIRE(is_canary(&res, sizeof res), "error %d but the result was written", out.rc);
    free(buf);
    return out;
  }
  out.res = res;
  REQUIRE(res.status == out.rc, "res.status %d, returned %d", res.status, out.rc);
  REQUIRE(res.finished == 1 && res.n_dropped == 0, "finished %d, n_dropped %ld", res.finished, res.n_dropped);
  REQUIRE(res.n_samples >= 1 && res.n_samples <= rows, "n_samples %ld, max_samples %ld", res.n_samples, rows);
  REQUIRE(is_canary(buf + 7 * res.n_samples, (size_t)(alloc - res.n_samples) * 7 * sizeof(double)),
          "rows past n_samples = %ld were written", res.n_samples);
  REQUIRE(buf[0] == 0.0, "first sample at t = %.17g", buf[0]);
  for (i = 0; i < res.n_samples; ++i) {
    int c;
    for (c = 0; c < 7; ++c) REQUIRE(isfinite(buf[7 * i + c]), "sample row %ld column %d is %g", i, c, buf[7 * i + c]);
    if (i > 0) REQUIRE(buf[7 * i] > buf[7 * (i - 1)], "sample times not increasing at row %ld", i);
  }
  for (i = 0; i < 6; ++i) REQUIRE(buf[1 + i] == (double)s0[i], "first sample is not s0");
  memcpy(out.last, buf + 7 * (res.n_samples - 1), sizeof out.last);
  if (rows_out) memcpy(rows_out, buf, (size_t)res.n_samples * 7 * sizeof(double));
  REQUIRE(res.t_end == out.last[0], "t_end %.17g, last sample at %.17g", res.t_end, out.last[0]);
  REQUIRE(res.t_end <= o->t_final, "t_end %.17g beyond t_final %.17g", res.t_end, o->t_final);
  REQUIRE(res.n_steps >= 0 && res.n_steps <= ceil(o->t_final / o->dt) + 1, "n_steps %ld", res.n_steps);
  {
    long double ref = hypotl(out.last[1], out.last[2]);
    REQUIRE(isfinite(res.e_end) || out.rc != AUVPOLAR_OK, "AUVPOLAR_OK with e_end = %g", res.e_end);
    REQUIRE(near_distance(res.e_end, ref), "e_end %.17g, hypot of the last sample %.17Lg", res.e_end, ref);
  }
  if (res.arrived) REQUIRE(res.e_end < o->e_stop, "arrived with e_end %g >= e_stop %g", res.e_end, o->e_stop);
  if (out.rc == AUVPOLAR_OK) {
    REQUIRE(res.arrived || res.t_end == o->t_final, "OK, not arrived, stopped at %.17g before t_final %.17g",
            res.t_end, o->t_final);
    REQUIRE(isfinite(res.error_estimate) && res.error_estimate >= 0 && res.error_estimate <= 1,
            "OK with error_estimate %g", res.error_estimate);
  }
  if (out.rc == AUVPOLAR_ERR_STIFF)
    REQUIRE(isfinite(res.dt_needed) && res.dt_needed >= 0 && res.dt_needed < o->dt, "stiff with dt_needed %g", res.dt_needed);
  if (o->max_steps > 0) REQUIRE(res.n_steps <= o->max_steps, "%ld steps, max_steps %ld", res.n_steps, o->max_steps);
  if (out.rc == AUVPOLAR_ERR_MAX_STEPS_RUN) REQUIRE(res.n_steps == o->max_steps, "stopped at %ld steps, max_steps %ld",
                                                    res.n_steps, o->max_steps);
  free(buf);
  return out;
}

static void fuzz_simulate(reader *r) {
  auvpolar_real s0[AUVPOLAR_NS], p[AUVPOLAR_NP], k[AUVPOLAR_NK_MAX], in[AUVPOLAR_NIN_MAX + 1];
  auvpolar_sim_options o;
  int law;
  uint8_t policy;
  long n, rows;
  law = law_args(r, s0, "s0", p, k, in);
  options(r, &o);
  policy = u8(r);
  cap_work(&o, STEP_CAP);
  n = auvpolar_max_samples(&o);
  if (n > ROW_CAP) return;   /* no buffer this size */
  /* the buffer the API asks for, one row less, or a few more */
  rows = policy % 4 == 2 ? n - 1 : policy % 4 == 3 ? n + policy / 4 % 8 : n;
  note("max_samples=%ld rows=%ld ", n, rows);
  {
    const auvpolar_real *a = ptr(r, s0), *b = ptr(r, p), *c = ptr(r, k);
    const auvpolar_sim_options *op = ptr(r, &o);
    int null_samples = ptr(r, &o) == NULL, null_res = ptr(r, &o) == NULL;
    simulate_checked(law, a, b, c, in, op, rows, null_res, null_samples, NULL);
  }
}

static void fuzz_simulate_batch(reader *r, int limited) {
  auvpolar_real s0[(AUVPOLAR_BLOCK + 1) * 6], s_end[(AUVPOLAR_BLOCK + 1) * 6], before[(AUVPOLAR_BLOCK + 1) * 6];
  auvpolar_real p[AUVPOLAR_NP], k[AUVPOLAR_NK_MAX], in[AUVPOLAR_NIN_MAX + 1];
  double t_end[AUVPOLAR_BLOCK + 1];
  int status[AUVPOLAR_BLOCK + 1];
  auvpolar_sim_options o;
  int law, rc, checked = AUVPOLAR_OK, alias;
  uint8_t nb;
  long n, i, given;
  law = law_arg(r);
  nb = u8(r);
  /* mostly a few trajectories, sometimes a full block and one more, sometimes a negative n */
  n = nb < 240 ? nb % (BATCH_MAX + 1) : nb < 250 ? AUVPOLAR_BLOCK + 1 : -(long)(nb - 249);
  alias = u8(r) & 1;
  note("n=%ld alias=%d ", n, alias);
  given = n > 0 ? (n < BATCH_MAX ? n : BATCH_MAX) : 0;
  for (i = 0; i < given; ++i) reals(r, s0 + 6 * i, 6, "s0");
  for (i = given; i < n; ++i) {   /* the rows of a long batch: the given ones, turned a little */
    int c;
    for (c = 0; c < 6; ++c) s0[6 * i + c] = s0[6 * (i % given) + c] * (auvpolar_real)(1.0 + 0.01 * (double)i);
  }
  reals(r, p, 6, "p");
  reals(r, k, AUVPOLAR_NK_MAX, "k");
  reals(r, in, AUVPOLAR_NIN_MAX, "in");
  options(r, &o);
  if (limited) o.max_steps = int_arg(r, "max_steps");   /* its refusal (< 0) is tested as it comes */
  cap_work(&o, n > BATCH_MAX ? STEP_CAP / 64 : STEP_CAP / (BATCH_MAX + 1));
  if (auvpolar_max_samples(&o) > ROW_CAP) return;
  memcpy(before, s0, sizeof s0);
  memset(s_end, CANARY, sizeof s_end);
  memset(t_end, CANARY, sizeof t_end);
  memset(status, CANARY, sizeof status);
  for (i = 0; i < (n > 0 ? n : 0) && !checked; ++i) checked = auvpolar_check_run(law, s0 + 6 * i, p, k, in, &o);
  {
    const auvpolar_real *a = ptr(r, s0), *b = ptr(r, p), *c = ptr(r, k);
    const auvpolar_sim_options *op = ptr(r, &o);
    auvpolar_real *se = ptr(r, alias ? s0 : s_end);
    double *te = ptr(r, t_end);
    int *st = ptr(r, status);
    int any_null = !a || !b || !c || !op || !se || !te || !st;
    rc = auvpolar_simulate_batch(law, n, a, b, c, in, op, se, te, st);
    REQUIRE(known_status(rc), "returned an unnamed status %d", rc);
    if (n < 0 || (n > 0 && (checked || any_null))) REQUIRE(rc != AUVPOLAR_OK, "OK (check_run says %d)", checked);
    if (rc != AUVPOLAR_OK || n <= 0) {
      REQUIRE(is_canary(s_end, sizeof s_end) && is_canary(t_end, sizeof t_end) && is_canary(status, sizeof status) &&
              memcmp(s0, before, sizeof s0) == 0, "status %d (n = %ld) but an output was written", rc, n);
      return;
    }
    if (!alias) REQUIRE(memcmp(s0, before, sizeof s0) == 0, "s0 was changed (no alias)");
  }
  {
    const auvpolar_real *ends = alias ? s0 : s_end;
    for (i = n; i < AUVPOLAR_BLOCK + 1; ++i) {
      REQUIRE(is_canary(t_end + i, sizeof *t_end) && is_canary(status + i, sizeof *status), "wrote row %ld of %ld", i, n);
      if (!alias) REQUIRE(is_canary(s_end + 6 * i, 6 * sizeof *s_end), "wrote s_end row %ld of %ld", i, n);
    }
    for (i = 0; i < n; ++i) {
      long rows = auvpolar_max_samples(&o);
      run_outcome one;
      int c;
      current_fn = "auvpolar_simulate (the batch's reference)";
      one = simulate_checked(law, before + 6 * i, p, k, in, &o, rows, 0, 0, NULL);
      current_fn = "auvpolar_simulate_batch";
      REQUIRE(run_status(one.rc), "the batch ran row %ld, auvpolar_simulate refused it (%d)", i, one.rc);
      REQUIRE(status[i] == one.rc, "row %ld: status %d, auvpolar_simulate %d", i, status[i], one.rc);
      REQUIRE(t_end[i] == one.res.t_end, "row %ld: t_end %.17g, auvpolar_simulate %.17g", i, t_end[i], one.res.t_end);
      for (c = 0; c < 6; ++c)
        REQUIRE((double)ends[6 * i + c] == one.last[1 + c], "row %ld: s_end[%d] %.17g, auvpolar_simulate %.17g", i, c,
                (double)ends[6 * i + c], one.last[1 + c]);
      if (status[i] == AUVPOLAR_OK) REQUIRE(finite_all(ends + 6 * i, 6), "row %ld: OK with a non-finite end", i);
    }
  }
}

static void fuzz_schedule_of(reader *r) {
  auvpolar_sim_options o;
  auvpolar_schedule sc;
  int rc;
  options(r, &o);
  memset(&sc, CANARY, sizeof sc);
  {
    const auvpolar_sim_options *op = ptr(r, &o);
    auvpolar_schedule *sp = ptr(r, &sc);
    rc = auvpolar_schedule_of(op, sp);
    REQUIRE(known_status(rc), "returned an unnamed status %d", rc);
    if (!op || !sp) { REQUIRE(rc != AUVPOLAR_OK && is_canary(&sc, sizeof sc), "OK or written with a NULL argument"); return; }
  }
  if (rc != AUVPOLAR_OK) { REQUIRE(is_canary(&sc, sizeof sc), "error %d but the schedule was written", rc); return; }
  /* the header's definition: n_full the largest n with n dt <= t_final, one short step after it if needed */
  REQUIRE(sc.n_full >= 1 && (double)sc.n_full * o.dt <= o.t_final && (double)(sc.n_full + 1) * o.dt > o.t_final,
          "n_full %ld for t_final %.17g, dt %.17g", sc.n_full, o.t_final, o.dt);
  REQUIRE(sc.n_steps == sc.n_full + ((double)sc.n_full * o.dt < o.t_final), "n_steps %ld, n_full %ld", sc.n_steps, sc.n_full);
  REQUIRE(sc.n_steps <= AUVPOLAR_MAX_STEPS + 1, "n_steps %ld", sc.n_steps);
  REQUIRE(sc.n_instants >= 0 && sc.n_instants <= AUVPOLAR_MAX_ROWS && sc.n_instants <= o.t_final / o.sample_dt + 1,
          "n_instants %ld for t_final / sample_dt = %.17g", sc.n_instants, o.t_final / o.sample_dt);
  REQUIRE(sc.max_rows == (sc.n_instants < sc.n_steps ? sc.n_instants : sc.n_steps) + 2, "max_rows %ld", sc.max_rows);
}

static int same_result(const auvpolar_sim_result *a, const auvpolar_sim_result *b) {
  return a->status == b->status && a->arrived == b->arrived && a->t_end == b->t_end && a->e_end == b->e_end &&
         a->n_steps == b->n_steps && a->n_samples == b->n_samples && a->error_estimate == b->error_estimate &&
         a->dt_needed == b->dt_needed && a->n_dropped == b->n_dropped && a->finished == b->finished;
}

/* auvpolar_run_start + auvpolar_run_advance in pieces of max_steps: the same as auvpolar_simulate. */
static void fuzz_run(reader *r) {
  auvpolar_real s0[AUVPOLAR_NS], p[AUVPOLAR_NP], k[AUVPOLAR_NK_MAX], in[AUVPOLAR_NIN_MAX + 1];
  auvpolar_sim_options o;
  auvpolar_run run;
  auvpolar_sim_result res, again;
  auvpolar_schedule sc;
  run_outcome one;
  double *buf, *ref;
  long n, chunk, calls = 0, prev_steps = 0, alloc;
  int law, rc, checked;
  law = law_args(r, s0, "s0", p, k, in);
  options(r, &o);
  chunk = int_arg(r, "max_steps");
  cap_work(&o, STEP_CAP);
  n = auvpolar_max_samples(&o);
  if (n > ROW_CAP) return;
  alloc = (n > 0 ? n : 0) + GUARD_ROWS;
  buf = malloc((size_t)alloc * 7 * sizeof(double));
  ref = malloc((size_t)alloc * 7 * sizeof(double));
  if (!buf || !ref) abort();
  memset(buf, CANARY, (size_t)alloc * 7 * sizeof(double));
  /* a run never started is refused, nothing written */
  memset(&run, CANARY, sizeof run);
  memset(&res, CANARY, sizeof res);
  REQUIRE(auvpolar_run_advance(&run, 1, &res) == AUVPOLAR_ERR_ARG && is_canary(&res, sizeof res),
          "advanced a run that was never started");
  REQUIRE(auvpolar_run_size() == sizeof(auvpolar_run), "auvpolar_run_size %lu", auvpolar_run_size());
  checked = auvpolar_check_run(law, s0, p, k, in, &o);
  {
    const auvpolar_real *a = ptr(r, s0), *b = ptr(r, p), *c = ptr(r, k);
    const auvpolar_sim_options *op = ptr(r, &o);
    auvpolar_run *rp = ptr(r, &run);
    double *bp = ptr(r, buf);
    rc = auvpolar_run_start(rp, law, a, b, c, in, op, bp, n);
    REQUIRE(known_status(rc), "run_start returned an unnamed status %d", rc);
    if (checked || !a || !b || !c || !op || !rp || !bp) REQUIRE(rc != AUVPOLAR_OK, "started, check_run says %d", checked);
  }
  if (rc != AUVPOLAR_OK) {
    REQUIRE(is_canary(buf, (size_t)alloc * 7 * sizeof(double)), "run_start error %d but samples were written", rc);
    goto done;
  }
  auvpolar_schedule_of(&o, &sc);
  if (chunk < 1) {
    memset(&res, CANARY, sizeof res);
    REQUIRE(auvpolar_run_advance(&run, chunk, &res) == AUVPOLAR_ERR_ARG && is_canary(&res, sizeof res),
            "advanced by max_steps %ld", chunk);
    chunk = 1 + (long)((unsigned long)chunk % 64);
  }
  do {
    memset(&res, CANARY, sizeof res);
    rc = auvpolar_run_advance(&run, chunk, &res);
    ++calls;
    REQUIRE(run_status(rc) && res.status == rc, "advance returned %d, res.status %d", rc, res.status);
    REQUIRE(res.n_samples >= 1 && res.n_samples <= n && is_canary(buf + 7 * n, GUARD_ROWS * 7 * sizeof(double)),
            "n_samples %ld of %ld rows", res.n_samples, n);
    REQUIRE(res.n_steps >= prev_steps && res.n_steps - prev_steps <= chunk, "%ld steps after %ld, max_steps %ld",
            res.n_steps, prev_steps, chunk);
    REQUIRE(calls <= sc.n_steps / chunk + 3, "%ld advances of %ld steps for %ld steps", calls, chunk, sc.n_steps);
    prev_steps = res.n_steps;
  } while (rc == AUVPOLAR_OK && !res.finished);
  REQUIRE(res.finished, "status %d but not finished", rc);
  memset(&again, CANARY, sizeof again);
  REQUIRE(auvpolar_run_advance(&run, chunk, &again) == rc && same_result(&res, &again), "a finished run changed");
  one = simulate_checked(law, s0, p, k, in, &o, n, 0, 0, ref);
  REQUIRE(one.rc == rc && same_result(&res, &one.res), "in pieces of %ld: status %d t_end %.17g n_samples %ld; "
          "auvpolar_simulate: %d %.17g %ld", chunk, rc, res.t_end, res.n_samples, one.rc, one.res.t_end, one.res.n_samples);
  REQUIRE(memcmp(buf, ref, (size_t)res.n_samples * 7 * sizeof(double)) == 0, "in pieces: other samples");
done:
  free(buf);
  free(ref);
}

/* ---- issue 21: the adaptive methods and the truth plant ---- */

/* The options with the adaptive fields after them: method (a byte), rtol, atol, h0, max_steps. */
static void adaptive_options(reader *r, auvpolar_sim_options *o) {
  options(r, o);
  o->method = u8(r) % AUVPOLAR_NMETHODS;
  note("method=%d ", o->method);
  o->rtol = real_d(r, "rtol");
  o->atol = real_d(r, "atol");
  o->h0 = real_d(r, "h0");
  o->max_steps = int_arg(r, "max_steps");
}

/* Bound an adaptive run's work: its attempts (max_steps 0 means MAX_STEPS) and its rows. */
static void cap_attempts(auvpolar_sim_options *o) {
  if (o->method != AUVPOLAR_METHOD_RK4 && (o->max_steps == 0 || o->max_steps > ATTEMPT_CAP)) {
    o->max_steps = ATTEMPT_CAP;
    note("[max_steps capped to %ld] ", o->max_steps);
  }
}

/* Rows of `cols` doubles: all finite, times strictly increasing from 0. */
static void require_rows(const double *rows, long n, int cols, const char *what) {
  long i;
  int c;
  for (i = 0; i < n; ++i) {
    for (c = 0; c < cols; ++c)
      REQUIRE(isfinite(rows[cols * i + c]), "%s row %ld of %ld, column %d is %g", what, i, n, c, rows[cols * i + c]);
    if (i > 0) REQUIRE(rows[cols * i] > rows[cols * (i - 1)], "%s times not increasing at row %ld", what, i);
  }
}

/* auvpolar_simulate with every method: rows finite, the method and the switch that ran reported. */
static void fuzz_simulate_adaptive(reader *r) {
  auvpolar_real s0[AUVPOLAR_NS], p[AUVPOLAR_NP], k[AUVPOLAR_NK_MAX], in[AUVPOLAR_NIN_MAX + 1];
  auvpolar_sim_options o;
  auvpolar_sim_result res;
  double *buf;
  long n, alloc;
  int law, rc, checked;
  law = law_args(r, s0, "s0", p, k, in);
  adaptive_options(r, &o);
  (void)u8(r);   /* the policy byte of FN_SIMULATE's layout */
  cap_attempts(&o);
  if (o.method == AUVPOLAR_METHOD_RK4) cap_work(&o, STEP_CAP);
  else if (auvpolar_max_samples(&o) > ROW_CAP) {
    o.sample_dt = o.t_final / (double)(ROW_CAP - 8);
    note("[sample_dt capped to %.17g] ", o.sample_dt);
  }
  n = auvpolar_max_samples(&o);
  if (n > ROW_CAP) return;
  alloc = (n > 0 ? n : 0) + GUARD_ROWS;
  buf = malloc((size_t)alloc * AUVPOLAR_ROW * sizeof(double));
  if (!buf) abort();
  memset(buf, CANARY, (size_t)alloc * AUVPOLAR_ROW * sizeof(double));
  memset(&res, CANARY, sizeof res);
  checked = auvpolar_check_run(law, s0, p, k, in, &o);
  rc = auvpolar_simulate(law, s0, p, k, in, &o, buf, n, &res);
  REQUIRE(known_status(rc), "returned an unnamed status %d", rc);
  REQUIRE(is_canary(buf + AUVPOLAR_ROW * (n > 0 ? n : 0), GUARD_ROWS * AUVPOLAR_ROW * sizeof(double)),
          "wrote past the %ld rows (status %d)", n, rc);
  if (checked) REQUIRE(!run_status(rc), "ran (status %d) although check_run says %d", rc, checked);
  if (!run_status(rc)) {
    REQUIRE(is_canary(buf, (size_t)alloc * AUVPOLAR_ROW * sizeof(double)) && is_canary(&res, sizeof res),
            "error %d but an output was written", rc);
    free(buf);
    return;
  }
  REQUIRE(res.status == rc && res.finished && res.n_samples >= 1 && res.n_samples <= n,
          "status %d/%d, finished %d, n_samples %ld of %ld", res.status, rc, res.finished, res.n_samples, n);
  require_rows(buf, res.n_samples, AUVPOLAR_ROW, "sample");   /* never OK beside an inf or NaN row */
  REQUIRE(buf[0] == 0 && res.t_end == buf[AUVPOLAR_ROW * (res.n_samples - 1)] && res.t_end <= o.t_final,
          "t_end %.17g, last row at %.17g", res.t_end, buf[AUVPOLAR_ROW * (res.n_samples - 1)]);
  if (rc == AUVPOLAR_OK) REQUIRE(res.arrived || res.t_end == o.t_final, "OK, stopped at %.17g", res.t_end);
  if (o.method != AUVPOLAR_METHOD_RK4) {
    if (rc == AUVPOLAR_ERR_MAX_STEPS_RUN)
      REQUIRE(res.n_steps + res.n_rejected == o.max_steps, "%ld + %ld attempts, max_steps %ld", res.n_steps,
              res.n_rejected, o.max_steps);
    if (o.method == AUVPOLAR_METHOD_AUTO) {   /* what actually ran */
      if (res.t_switch >= 0) REQUIRE(res.n_jac > 0 && res.t_switch <= res.t_end, "switched at %.17g (t_end %.17g) with "
                                     "%ld Jacobians", res.t_switch, res.t_end, res.n_jac);
      if (res.method_used == AUVPOLAR_METHOD_RODAS4) REQUIRE(res.n_jac > 0 && res.t_switch >= 0,
                                                             "RODAS4 reported, %ld Jacobians", res.n_jac);
    } else {
      REQUIRE(res.method_used == o.method && res.t_switch == -1, "method %d reported %d, t_switch %g", o.method,
              res.method_used, res.t_switch);
    }
  }
  free(buf);
}

static void truth_args(reader *r, auvpolar_truth_options *t) {
  memset(t, 0, sizeof *t);
  reals_d(r, t->tau_max, AUVPOLAR_NTAU, "tau_max");
  reals_d(r, t->tau_rate_max, AUVPOLAR_NTAU, "tau_rate_max");
  reals(r, t->p_truth, AUVPOLAR_NP, "p_truth");
  t->vc_x = real_d(r, "vc_x");
  t->vc_y = real_d(r, "vc_y");
  t->gm_tau = real_d(r, "gm_tau");
  t->gm_sigma = real_d(r, "gm_sigma");
  reals_d(r, t->noise_sigma, AUVPOLAR_NS, "noise_sigma");
  t->f_c = real_d(r, "f_c");
  t->delay = int_arg(r, "delay");
  t->hold_radius = real_d(r, "hold_radius");
  t->seed = (unsigned)int_arg(r, "seed");
  t->index = u8(r);
}

/* A truth metric that is not finite: t_arrival is NaN exactly when the run did not arrive. */
static int metrics_finite(const auvpolar_truth_metrics *m) {
  int i;
  if (m->arrived ? !isfinite(m->t_arrival) : !isnan(m->t_arrival)) return 0;
  if (!isfinite(m->t_end) || !isfinite(m->e_end) || !isfinite(m->e_min) || !isfinite(m->abs_phi_end) ||
      !isfinite(m->energy) || !isfinite(m->error_estimate))
    return 0;
  for (i = 0; i < AUVPOLAR_NS - 3; ++i)
    if (!isfinite(m->abs_nu_end[i])) return 0;
  for (i = 0; i < AUVPOLAR_NTAU; ++i)
    if (!isfinite(m->peak[i]) || !isfinite(m->sat_time[i]) || !isfinite(m->tv[i])) return 0;
  return 1;
}

/* auvpolar_truth_simulate: every method but rodas4 (refused), max_steps honoured (an adaptive run's capped at ATTEMPT_CAP), rows and control rows finite, OK metrics
 * finite, abs_phi_end the |phi| of auvpolar_to_polar at the last row. */
static void fuzz_truth(reader *r) {
  auvpolar_real s0[AUVPOLAR_NS], p[AUVPOLAR_NP], k[AUVPOLAR_NK_MAX], in[AUVPOLAR_NIN_MAX + 1], last[AUVPOLAR_NS], pol[3];
  auvpolar_sim_options o;
  auvpolar_truth_options t;
  auvpolar_sim_result res;
  auvpolar_truth_metrics m;
  double *buf, *ctl;
  long n, alloc, i;
  int law, rc, checked, with_controls;
  law = law_args(r, s0, "s0", p, k, in);
  adaptive_options(r, &o);
  truth_args(r, &t);
  with_controls = u8(r) & 1;
  cap_work(&o, STEP_CAP);
  cap_attempts(&o);
  n = auvpolar_max_samples(&o);
  if (n > ROW_CAP) return;
  alloc = (n > 0 ? n : 0) + GUARD_ROWS;
  buf = malloc((size_t)alloc * AUVPOLAR_ROW * sizeof(double));
  ctl = malloc((size_t)alloc * AUVPOLAR_TRUTH_CROW * sizeof(double));
  if (!buf || !ctl) abort();
  memset(buf, CANARY, (size_t)alloc * AUVPOLAR_ROW * sizeof(double));
  memset(ctl, CANARY, (size_t)alloc * AUVPOLAR_TRUTH_CROW * sizeof(double));
  memset(&res, CANARY, sizeof res);
  memset(&m, CANARY, sizeof m);
  checked = auvpolar_truth_check(law, s0, p, k, in, &t, &o);
  if (o.method == AUVPOLAR_METHOD_RODAS4) REQUIRE(checked != AUVPOLAR_OK, "truth_check accepted method %d", o.method);
  rc = auvpolar_truth_simulate(law, s0, p, k, in, &t, &o, buf, n, with_controls ? ctl : NULL, &res, &m);
  REQUIRE(known_status(rc), "returned an unnamed status %d", rc);
  REQUIRE(is_canary(buf + AUVPOLAR_ROW * (n > 0 ? n : 0), GUARD_ROWS * AUVPOLAR_ROW * sizeof(double)) &&
          is_canary(ctl + AUVPOLAR_TRUTH_CROW * (n > 0 ? n : 0), GUARD_ROWS * AUVPOLAR_TRUTH_CROW * sizeof(double)),
          "wrote past the %ld rows (status %d)", n, rc);
  if (checked) REQUIRE(rc == checked, "ran (status %d) although truth_check says %d", rc, checked);
  if (!run_status(rc)) {
    REQUIRE(is_canary(buf, (size_t)alloc * AUVPOLAR_ROW * sizeof(double)) &&
            is_canary(ctl, (size_t)alloc * AUVPOLAR_TRUTH_CROW * sizeof(double)) &&
            is_canary(&res, sizeof res) && is_canary(&m, sizeof m), "error %d but an output was written", rc);
    goto done;
  }
  REQUIRE(res.status == rc && m.status == rc && res.n_samples >= 1 && res.n_samples <= n,
          "status %d/%d/%d, n_samples %ld of %ld", res.status, m.status, rc, res.n_samples, n);
  require_rows(buf, res.n_samples, AUVPOLAR_ROW, "sample");
  if (with_controls) require_rows(ctl, res.n_samples, AUVPOLAR_TRUTH_CROW, "control");
  REQUIRE(res.t_end == buf[AUVPOLAR_ROW * (res.n_samples - 1)] && m.t_end == res.t_end && m.n_steps == res.n_steps,
          "t_end %.17g/%.17g, last row at %.17g", res.t_end, m.t_end, buf[AUVPOLAR_ROW * (res.n_samples - 1)]);
  if (o.max_steps > 0) REQUIRE(m.n_steps <= o.max_steps, "%ld steps, max_steps %ld", m.n_steps, o.max_steps);
  /* RK4 stops at exactly max_steps steps; an adaptive run at max_steps attempts, which are its accepted
   * and rejected steps and the steps retaken at a saturation switch */
  if (rc == AUVPOLAR_ERR_MAX_STEPS_RUN && o.method == AUVPOLAR_METHOD_RK4)
    REQUIRE(m.n_steps == o.max_steps, "stopped at %ld of max_steps %ld", m.n_steps, o.max_steps);
  if (o.method != AUVPOLAR_METHOD_RK4 && o.max_steps > 0)
    REQUIRE(res.n_steps + res.n_rejected <= o.max_steps, "%ld + %ld attempts, max_steps %ld", res.n_steps,
            res.n_rejected, o.max_steps);
  if (rc == AUVPOLAR_OK) REQUIRE(metrics_finite(&m), "OK with a metric not finite (energy %g, abs_phi_end %g)",
                                 m.energy, m.abs_phi_end);
  for (i = 0; i < AUVPOLAR_NS; ++i) last[i] = (auvpolar_real)buf[AUVPOLAR_ROW * (res.n_samples - 1) + 1 + i];
  if (auvpolar_to_polar(last, pol) == AUVPOLAR_OK)
    REQUIRE(m.abs_phi_end == fabs((double)pol[2]) && m.abs_phi_end <= (double)(auvpolar_real)PI, "abs_phi_end %.17g, |phi| of the last row %.17g",
            m.abs_phi_end, fabs((double)pol[2]));
  /* station keeping: a run with a hold radius goes on after its arrival; the hold's metrics are
   * there exactly when it arrived, t_left after the arrival and no later than the end, the final hold
   * (t_settled) from the arrival when it never left, else NaN or in [t_arrival, t_end] */
  if (t.hold_radius > 0 && rc == AUVPOLAR_OK) REQUIRE(res.t_end == o.t_final, "held run ended at %.17g", res.t_end);
  if (t.hold_radius > 0 && m.arrived) {
    REQUIRE(m.e_hold_max >= 0 && (isnan(m.t_left) || (m.t_left >= m.t_arrival && m.t_left <= m.t_end &&
                                                     m.e_hold_max > t.hold_radius)),
            "hold: e_hold_max %.17g, t_left %.17g, t_arrival %.17g, t_end %.17g", m.e_hold_max, m.t_left,
            m.t_arrival, m.t_end);
    REQUIRE(isnan(m.t_left) ? m.t_settled == m.t_arrival
                            : isnan(m.t_settled) || (m.t_settled >= m.t_arrival && m.t_settled <= m.t_end),
            "final hold: t_settled %.17g, t_left %.17g, t_arrival %.17g, t_end %.17g", m.t_settled, m.t_left,
            m.t_arrival, m.t_end);
  } else {
    REQUIRE(isnan(m.e_hold_max) && isnan(m.t_left) && isnan(m.t_settled),
            "no hold, yet e_hold_max %.17g, t_left %.17g, t_settled %.17g", m.e_hold_max, m.t_left, m.t_settled);
  }
done:
  free(buf);
  free(ctl);
}

static void fuzz_truth_noise(reader *r) {
  auvpolar_truth_options t;
  double out[AUVPOLAR_NS];
  long j;
  int rc;
  truth_args(r, &t);
  j = int_arg(r, "j");
  memset(out, CANARY, sizeof out);
  rc = auvpolar_truth_noise(&t, j, out);
  REQUIRE(known_status(rc), "returned an unnamed status %d", rc);
  if (rc != AUVPOLAR_OK) REQUIRE(is_canary(out, sizeof out), "error %d but the noise was written", rc);
  else {
    int i;
    for (i = 0; i < AUVPOLAR_NS; ++i) REQUIRE(isfinite(out[i]), "OK with noise[%d] = %g", i, out[i]);
  }
}

static void fuzz_truth_vc(reader *r) {
  auvpolar_truth_options t;
  double vc[2], h;
  long n;
  int rc;
  truth_args(r, &t);
  n = int_arg(r, "n");
  h = real_d(r, "h");
  if (n > VC_CAP) { n %= VC_CAP; note("[n reduced to %ld] ", n); }
  memset(vc, CANARY, sizeof vc);
  rc = auvpolar_truth_vc(&t, n, h, vc);
  REQUIRE(known_status(rc), "returned an unnamed status %d", rc);
  if (rc != AUVPOLAR_OK) REQUIRE(is_canary(vc, sizeof vc), "error %d but V_c was written", rc);
  else REQUIRE(isfinite(vc[0]) && isfinite(vc[1]), "OK with V_c = (%g, %g)", vc[0], vc[1]);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  reader r;
  int fn;
  memset(&r, 0, sizeof r);
  r.data = data;
  r.size = size;
  trace_len = 0;
  trace[0] = 0;
  fn = u8(&r) % FN_COUNT;
  r.nulls = u8(&r);
  current_fn = fn_name(fn);
  switch (fn) {
    case FN_STRERROR: {
      int st = int_arg(&r, "status");
      const char *msg = auvpolar_strerror(st);
      REQUIRE(msg && msg[0], "no message for %d", st);
      break;
    }
    case FN_TO_POLAR: fuzz_to_polar(&r); break;
    case FN_PLANT: fuzz_plant(&r); break;
    case FN_RK4_STEP: fuzz_rk4_step(&r); break;
    case FN_MAX_SAMPLES: fuzz_max_samples(&r); break;
    case FN_SIMULATE: fuzz_simulate(&r); break;
    case FN_CHECK_RUN: fuzz_check_run(&r); break;
    case FN_DOUBLING_NORM: fuzz_doubling_norm(&r); break;
    case FN_SIMULATE_BATCH: fuzz_simulate_batch(&r, 0); break;
    case FN_SIMULATE_BATCH_LIMITED: fuzz_simulate_batch(&r, 1); break;
    case FN_SIMULATE_ADAPTIVE: fuzz_simulate_adaptive(&r); break;
    case FN_TRUTH: fuzz_truth(&r); break;
    case FN_TRUTH_NOISE: fuzz_truth_noise(&r); break;
    case FN_TRUTH_VC: fuzz_truth_vc(&r); break;
    case FN_SCHEDULE_OF: fuzz_schedule_of(&r); break;
    case FN_RUN: fuzz_run(&r); break;
    case FN_RUN_SIZE: REQUIRE(auvpolar_run_size() == sizeof(auvpolar_run), "auvpolar_run_size %lu", auvpolar_run_size()); break;
    default: fuzz_tau(&r, fn - FN_TAU0); break;   /* FN_TAU0 .. FN_PLANT - 1: one per law */
  }
  return 0;
}
