/* Benchmark-only C: the clocks. Wall time (CLOCK_MONOTONIC) is what a user waits for; the
 * CPU time of the calling thread (CLOCK_THREAD_CPUTIME_ID) leaves out the time the scheduler
 * gave to other processes, which on this shared machine is most of the noise. Each timing
 * function returns the wall time and leaves the CPU time where BENCH_CPU_GETTER reads it. */
#ifndef BENCH_TIMING_H
#define BENCH_TIMING_H
#include <time.h>

static double bench_clock_s(clockid_t id) {
  struct timespec ts;
  clock_gettime(id, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double last_cpu_s;  /* the CPU time of the last timed call (benchmark state, one caller thread) */

/* t[0] wall, t[1] cpu at the start; then stop() stores the cpu span and returns the wall span */
#define BENCH_START(t) (t[0] = bench_clock_s(CLOCK_MONOTONIC), t[1] = bench_clock_s(BENCH_CPU_CLOCK))
#define BENCH_STOP(t) (last_cpu_s = bench_clock_s(BENCH_CPU_CLOCK) - t[1], bench_clock_s(CLOCK_MONOTONIC) - t[0])
#define BENCH_CPU_GETTER(name) \
  double name(void) { return last_cpu_s; }
#endif
