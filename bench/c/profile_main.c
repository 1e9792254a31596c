/* Benchmark-only C: the program bench/run.py runs under valgrind --tool=callgrind (perf needs
 * hardware counters this VM does not expose) to count instructions per function: Section 4
 * with the paper's law (argv[1] = check_every), then PROFILE_TAU evaluations of the forces
 * through the public API and through the kernel alone. */
#include <stdio.h>
#include <stdlib.h>
#include "auvpolar.h"

#define PROFILE_TAU 100000L
double bench_tau_api(long n, const double *xi, const double *p, const double *k, double acc[3], long *nerr);
double bench_tau_kernel(long n, const double *xi, const double *p, const double *k, double acc[3]);

int main(int argc, char **argv) {
  static double rows[7 * 3100], xi[5 * PROFILE_TAU];
  const double p[6] = {1.1274, 1.8902, 0.1278, 0.0385, 0.1183, 0.0308}, k[5] = {1, 1, 3, 2, 1};
  /* Section 4, s0 = (-100 cos(pi/3), -100 sin(pi/3), pi/3 - pi/4, 3, 1, 2) */
  const double s0[6] = {-50.0, -86.60254037844386, 0.26179938779914941, 3, 1, 2};
  auvpolar_sim_options o = {30, 1e-3, 1e-10, 0.01, 0, 1e-6};
  auvpolar_sim_result r;
  double acc[3];
  long i, nerr;
  int rc;
  o.check_every = argc > 1 ? atoi(argv[1]) : 0;
  rc = auvpolar_simulate(AUVPOLAR_LAW_PAPER, s0, p, k, 0.0, &o, rows, 3100, &r);
  for (i = 0; i < PROFILE_TAU; ++i) {
    xi[5 * i] = 1.0 + (double)(i % 997);
    xi[5 * i + 1] = -3.0 + 6.0 * (double)(i % 1009) / 1009.0;
    xi[5 * i + 2] = 0.5 + 1e-3 * (double)(i % 101);
    xi[5 * i + 3] = -1.0 + 1e-3 * (double)(i % 103);
    xi[5 * i + 4] = 0.25 - 1e-3 * (double)(i % 107);
  }
  bench_tau_api(PROFILE_TAU, xi, p, k, acc, &nerr);
  bench_tau_kernel(PROFILE_TAU, xi, p, k, acc);
  printf("status %d steps %ld e_end %.3e tau_sum %.6e\n", rc, r.n_steps, r.e_end, acc[0] + acc[1] + acc[2]);
  return rc;
}
