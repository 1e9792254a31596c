/* The generated C library on aarch64, run under qemu-user by tests/test_c_aarch64.py (built there
 * with the cross compiler at the library's strict flags). Reads lines of doubles as 16-digit hex
 * bit patterns on stdin, writes the results as hex bit patterns, one line per input line:
 *   fm LIST         LIST: sin cos (x) -> bits flag, per function;  atan2 hypot (a b) -> bits flag
 *   tau             law x[n_xi] p[NP] k[n_k] in[n_in]  -> rc tau[NTAU] (NaN unless rc == 0),
 *                   then CasADi's kernel k_tau_<law>: its rc and forces
 *   rhs             law s[NS] p k in -> the printed kernel inline_rhs_<law>: its flag and s_dot,
 *                   then CasADi's kernel k_rhs_<law>: rc and s_dot
 *   simulate        law method s0[NS] p k in -> rc n_steps t_end s_end[NS] (t_final and the
 *                   tolerances fixed below)
 *   info            (no input) whether the header's two-lane form, the target's FMA and the
 *                   header's FMA form of sin/cos (the one whose proof bounds it) are on
 * The law is its enum value, the method too (decimal words). The law table (driver_laws.h: the
 * calls of each law, written from spec.json by the test) is included only without DRIVER_FM_ONLY,
 * the build of the maths alone (for -DAUVPOLAR_FM_SCALAR against the vector form). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#ifdef DRIVER_FM_ONLY
#include "auvpolar_fastmath.h"
#else
#include "auvpolar_inline.h"
#include "auvpolar_kernels.h"
#include "driver_laws.h"
#endif
#ifndef AUVPOLAR_INLINE_MATHS
#error "the inline maths are off in this build"
#endif

#define MAX_WORDS 64

static double from_hex(const char *w) {
  uint64_t b = (uint64_t)strtoull(w, NULL, 16);
  double x;
  memcpy(&x, &b, sizeof x);
  return x;
}

static void put(double x) {
  uint64_t b;
  memcpy(&b, &x, sizeof b);
  printf(" %016llx", (unsigned long long)b);
}

/* the words of one line: at most MAX_WORDS, returns their count (-1 past it) */
static int split(char *line, char **words) {
  int n = 0;
  char *w = strtok(line, " \t\r\n");
  while (w) {
    if (n == MAX_WORDS) return -1;
    words[n++] = w;
    w = strtok(NULL, " \t\r\n");
  }
  return n;
}

static int fm(const char *fn, char **w, int n) {
  unsigned bad = 0;
  double v;
  if (!strcmp(fn, "sin") || !strcmp(fn, "cos")) {
    if (n < 1) return 1;
    v = fn[0] == 's' ? auvpolar_fm_sin_nc(from_hex(w[0]), &bad) : auvpolar_fm_cos_nc(from_hex(w[0]), &bad);
  } else if (!strcmp(fn, "atan2") || !strcmp(fn, "hypot")) {
    if (n < 2) return 1;
    v = fn[0] == 'a' ? auvpolar_fm_atan2_nc(from_hex(w[0]), from_hex(w[1]), &bad)
                     : auvpolar_fm_hypot_nc(from_hex(w[0]), from_hex(w[1]), &bad);
  } else {
    return 1;
  }
  put(v);
  printf(" %u", bad);
  return 0;
}

#ifndef DRIVER_FM_ONLY
/* the inputs of a law's line after the law's word: x (n_x of them), p, k, in; 1 if too few */
static int law_args(const struct driver_law *L, int n_x, char **w, int n, double *x, double *p, double *k,
                    double *in) {
  int i, at = 0;
  if (n != n_x + AUVPOLAR_NP + L->n_k + L->n_in) return 1;
  for (i = 0; i < n_x; ++i) x[i] = from_hex(w[at++]);
  for (i = 0; i < AUVPOLAR_NP; ++i) p[i] = from_hex(w[at++]);
  for (i = 0; i < L->n_k; ++i) k[i] = from_hex(w[at++]);
  for (i = 0; i < L->n_in; ++i) in[i] = from_hex(w[at++]);
  return 0;
}

static int library(const char *mode, char **w, int n) {
  double x[AUVPOLAR_NS + 1], p[AUVPOLAR_NP], k[AUVPOLAR_NK_MAX + 1], in[AUVPOLAR_NIN_MAX + 1];
  double out[AUVPOLAR_NS], ref[AUVPOLAR_NS];
  const struct driver_law *L;
  int i, law, rc, method = 0;
  if (n < 1) return 1;
  law = atoi(w[0]);
  if (law < 0 || law >= DRIVER_NLAWS) return 1;
  L = &DRIVER_LAWS[law];
  if (!strcmp(mode, "tau")) {
    if (law_args(L, L->n_xi, w + 1, n - 1, x, p, k, in)) return 1;
    for (i = 0; i < AUVPOLAR_NTAU; ++i) out[i] = ref[i] = NAN;
    rc = L->tau(x, p, k, in, out);
    printf(" %d", rc);
    for (i = 0; i < AUVPOLAR_NTAU; ++i) put(out[i]);
    rc = L->k_tau(x, p, k, in, ref);
    printf(" %d", rc);
    for (i = 0; i < AUVPOLAR_NTAU; ++i) put(ref[i]);
  } else if (!strcmp(mode, "rhs")) {
    if (law_args(L, AUVPOLAR_NS, w + 1, n - 1, x, p, k, in)) return 1;
    for (i = 0; i < AUVPOLAR_NS; ++i) out[i] = ref[i] = NAN;
    printf(" %u", L->rhs(x, p, k, in, out));
    for (i = 0; i < AUVPOLAR_NS; ++i) put(out[i]);
    printf(" %d", L->k_rhs(x, p, k, in, ref));
    for (i = 0; i < AUVPOLAR_NS; ++i) put(ref[i]);
  } else if (!strcmp(mode, "simulate")) {
    auvpolar_sim_options opt;
    auvpolar_sim_result res;
    double rows[AUVPOLAR_ROW * 8];
    if (n < 2) return 1;
    method = atoi(w[1]);
    if (law_args(L, AUVPOLAR_NS, w + 2, n - 2, x, p, k, in)) return 1;
    memset(&opt, 0, sizeof opt);
    opt.method = method;
    opt.t_final = opt.sample_dt = 10.0;
    opt.dt = 0.0123;              /* not a divisor of t_final: the last RK4 step is a short one */
    opt.e_stop = 1e-6;
    opt.rtol = 1e-10;
    opt.atol = 1e-12;
    if (auvpolar_max_samples(&opt) > 8) return 1;
    rc = auvpolar_simulate(law, x, p, k, in, &opt, rows, 8, &res);
    printf(" %d %ld", rc, rc ? 0L : res.n_steps);
    put(rc ? 0.0 : res.t_end);
    for (i = 0; i < AUVPOLAR_NS; ++i) put(rc ? 0.0 : rows[AUVPOLAR_ROW * (res.n_samples - 1) + 1 + i]);
  } else {
    return 1;
  }
  return 0;
}
#endif

int main(int argc, char **argv) {
  char line[4096], *w[MAX_WORDS];
  int i, n;
  long lines = 0;
  if (argc < 2) return 2;
  if (!strcmp(argv[1], "info")) {   /* the forms this build takes */
#ifdef AUVPOLAR_FM_VECTOR
    printf("vector 1");
#else
    printf("vector 0");
#endif
#ifdef __ARM_FEATURE_FMA
    printf(" fma 1");
#else
    printf(" fma 0");
#endif
#ifdef AUVPOLAR_FM_FMA
    printf(" fm_fma 1\n");
#else
    printf(" fm_fma 0\n");
#endif
    return 0;
  }
  while (fgets(line, sizeof line, stdin)) {
    n = split(line, w);
    if (n < 0) return 2;
    if (!strcmp(argv[1], "fm")) {
      for (i = 2; i < argc; ++i)
        if (fm(argv[i], w, n)) return 2;
    } else {
#ifdef DRIVER_FM_ONLY
      return 2;
#else
      if (library(argv[1], w, n)) return 2;
#endif
    }
    printf("\n");
    ++lines;
  }
  return lines > 0 ? 0 : 2;
}
