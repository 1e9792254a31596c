/* Benchmark-only C: timing loops that keep the work inside C, so a figure measures the generated
 * code and not the ctypes call (1-13 us, DESIGN.md). The Python side repeats and takes medians.
 * Each loop returns its wall time (CLOCK_MONOTONIC: what a user waits for) and leaves its thread's
 * CPU time (which leaves out what the scheduler gave to other processes, most of this shared
 * machine's noise) for bench_last_cpu. */
#define _POSIX_C_SOURCE 200809L
#include "loop.h"               /* the clock and the loop, shared with bench/peer_symforce.py's C++ */
#include "auvpolar_private.h"   /* the kernels' casadi_real: the kernel is timed alone too */
#include "auvpolar_kernels.h"
#include "auvpolar_inline.h"    /* the printed kernels, timed alone */

/* n evaluations through auvpolar_tau_paper, the public API with its input checks */
double bench_tau_api(long n, long passes, const double *xi, const double *p, const double *k, double acc[3], long *nerr) {
  TAU_LOOP(auvpolar_tau_paper);
}

/* the same through the CasADi kernel auvpolar_k_tau_paper alone (no checks) */
double bench_tau_kernel(long n, long passes, const double *xi, const double *p, const double *k, double acc[3]) {
  TAU_LOOP_BODY((auvpolar_k_tau_paper(arg, res, 0, 0, 0), 0), (void)bad);
}
/* the public call's own printed kernel alone (auvpolar_inline.h: call-free sin and cos, no checks),
 * called out of line as the kernels above are, so nothing of it is hoisted out of the loop */
__attribute__((noinline)) static int inline_tau_paper_call(const double *x, const double *p, const double *k,
                                                          double *tau) {
  return (int)inline_tau_paper(x, p, k, 0, tau);
}

double bench_tau_inline(long n, long passes, const double *xi, const double *p, const double *k, double acc[3], long *nerr) {
  TAU_LOOP(inline_tau_paper_call);
}

/* n evaluations through the prepared controller: p and k checked once, x per call */
static auvpolar_controller bench_ctl;
static int prepared_call(const double *x, const double *p, const double *k, double *tau) {
  (void)p, (void)k;
  return auvpolar_tau_paper_prepared(&bench_ctl, x, tau);
}

double bench_tau_prepared(long n, long passes, const double *xi, const double *p, const double *k, double acc[3], long *nerr) {
  if (auvpolar_prepare(&bench_ctl, AUVPOLAR_LAW_PAPER, p, k)) { *nerr = n * passes; return 0; }
  {
    TAU_LOOP(prepared_call);
  }
}

/* The clock: n iterations of a chain of 8 dependent integer adds (1 cycle each on any x86 core
 * since 1993) take 8n cycles. */
double bench_clock(long n, long *sink) {
  volatile long seed = 1;
  long a = seed, i;
  double t0[2], wall;
  BENCH_START(t0);
  for (i = 0; i < n; ++i) {
#if defined(__x86_64__) || defined(__i386__)
    __asm__ volatile("add %1, %0\n\tadd %1, %0\n\tadd %1, %0\n\tadd %1, %0\n\t"
                     "add %1, %0\n\tadd %1, %0\n\tadd %1, %0\n\tadd %1, %0" : "+r"(a) : "r"(i));
#else
    a += i; a += i; a += i; a += i; a += i; a += i; a += i; a += i;
#endif
  }
  wall = BENCH_STOP(t0);
  *sink = a;
  return wall;
}
