/* Benchmark-only C: a fast path for auvpolar_tau_paper's input checks (a prototype).
 *
 * The library checks p, k and xi one value and one branch at a time (callgrind: ~220
 * instructions per call outside the kernel, more than the kernel's own). Here the common case
 * is one test: x * 0 is 0 for a finite x and NaN otherwise, so a sum of x_i * 0 is 0 exactly
 * when every x_i is finite; masses and gains are tested through their minimum. Only when that
 * test fails is the library's function called, to name the error with its usual codes and
 * order: the results and the codes are those of the library, the common case is cheaper. */
#ifndef BENCH_FASTPATH_H
#define BENCH_FASTPATH_H
#include <string.h>

static inline int fp_all_finite(const double *a, int n) {
  double z = 0;
  int i;
  for (i = 0; i < n; ++i) z += a[i] * 0.0;
  return z == 0;
}

static inline double fp_min(const double *a, int n) {
  double m = a[0];
  int i;
  for (i = 1; i < n; ++i) m = a[i] < m ? a[i] : m;
  return m;
}

/* KERNEL: the CasADi kernel (auvk_tau_paper); SLOW: the library's checked function */
#define FASTPATH_TAU(name, KERNEL, SLOW)                                                        \
  int name(const double xi[5], const double p[6], const double k[5], double tau[3]) {          \
    double out[3];                                                                             \
    const double *arg[3];                                                                      \
    double *res[1];                                                                            \
    if (p && k && xi && tau && fp_all_finite(p, 6) + fp_all_finite(k, 5) + fp_all_finite(xi, 5) == 3 && \
        fp_min(p, 3) > 0 && fp_min(k, 5) > 0 && xi[0] >= AUVPOLAR_E_MIN) {                     \
      arg[0] = xi; arg[1] = p; arg[2] = k; res[0] = out;                                       \
      if (KERNEL(arg, res, 0, 0, 0) == 0 && fp_all_finite(out, 3)) {                           \
        memcpy(tau, out, sizeof out);                                                          \
        return AUVPOLAR_OK;                                                                    \
      }                                                                                        \
    }                                                                                          \
    return SLOW(xi, p, k, tau);                                                                \
  }
#endif
