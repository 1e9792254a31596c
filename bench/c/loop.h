/* The bench's clock and its timing loop, for harness.c and for bench/peer_symforce.py's C++ (one
 * shape for every controller row): a loop returns its wall time and leaves its thread's CPU time for
 * bench_last_cpu. Included once per library. */
#ifndef AUVPOLAR_BENCH_LOOP_H
#define AUVPOLAR_BENCH_LOOP_H
#include <time.h>

static double now(clockid_t id) {
  struct timespec ts;
  clock_gettime(id, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double last_cpu_s;  /* the CPU time of the last timed call (one caller thread) */
#ifdef __cplusplus
extern "C" double bench_last_cpu(void);
#endif
double bench_last_cpu(void) { return last_cpu_s; }
#define BENCH_START(t) (t[0] = now(CLOCK_MONOTONIC), t[1] = now(CLOCK_THREAD_CPUTIME_ID))
#define BENCH_STOP(t) (last_cpu_s = now(CLOCK_THREAD_CPUTIME_ID) - t[1], now(CLOCK_MONOTONIC) - t[0])

/* passes over n states (xi: n rows of 5), the forces summed into acc so that no work is dropped;
 * TAU_LOOP counts the non-zero codes */
#define TAU_LOOP_BODY(CALL, BAD)                                                             \
  double tau[3], a0 = 0, a1 = 0, a2 = 0, t0[2], wall;                                        \
  const double *arg[3] = {0, p, k};                                                          \
  double *res[1] = {tau};                                                                    \
  long i, pass, bad = 0;                                                                     \
  BENCH_START(t0);                                                                           \
  for (pass = 0; pass < passes; ++pass)                                                      \
    for (i = 0; i < n; ++i) {                                                                \
      arg[0] = xi + 5 * i;                                                                   \
      if (CALL) { ++bad; continue; }                                                         \
      a0 += tau[0]; a1 += tau[1]; a2 += tau[2];                                              \
    }                                                                                        \
  wall = BENCH_STOP(t0);                                                                     \
  acc[0] = a0; acc[1] = a1; acc[2] = a2;                                                     \
  BAD;                                                                                       \
  return wall
#define TAU_LOOP(fn) TAU_LOOP_BODY(fn(arg[0], p, k, tau), (void)res; *nerr = bad)
#endif
