/* Proposal (bench/proposals/README.md): the generated kernels compiled a second time with the
 * inline sin, cos and atan2 of fastmath.h in place of libm's, every symbol static or renamed,
 * so one shared library holds both and the bench compares them in one run. Nothing of the
 * generated code is changed: it is #included with the three maths names redefined. */
#define _POSIX_C_SOURCE 200809L
#include "fastmath.h"
#define BENCH_CPU_CLOCK CLOCK_THREAD_CPUTIME_ID
#include "timing.h"
#include "tau_loops.h"

#define AUVPOLAR_LIBM_MATHS   /* the library's own inline sin/cos off: these are the proposal's */
#define sin am_sin
#define cos am_cos
#define atan2 am_atan2
#define CASADI_SYMBOL_EXPORT static
#define CASADI_CODEGEN_PREFIX
#define CODEGEN_PREFIX fm_kernels_
#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wunused-function"
#endif
#include "auvpolar_kernels.c"
#undef sin
#undef cos
#undef atan2

BENCH_CPU_GETTER(bench_fm_last_cpu)

/* out[i] = f(x[i]) (or f(y[i], x[i])) for which = 0 sin, 1 cos, 2 atan2: inline when fast, libm's
 * otherwise, for the accuracy check */
void bench_fm_eval(int which, int fast, long n, const double *x, const double *y, double *out) {
  long i;
  for (i = 0; i < n; ++i) {
    switch (which) {
      case 0: out[i] = fast ? am_sin(x[i]) : sin(x[i]); break;
      case 1: out[i] = fast ? am_cos(x[i]) : cos(x[i]); break;
      default: out[i] = fast ? am_atan2(y[i], x[i]) : atan2(y[i], x[i]); break;
    }
  }
}

/* the tau kernel with the inline maths, alone (no checks) */
double bench_fm_tau_kernel(long n, const double *xi, const double *p, const double *k, double acc[3]) {
  TAU_KERNEL_LOOP();
}
