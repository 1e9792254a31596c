/* Benchmark-only C: the program bench/run.py runs under valgrind --tool=callgrind (perf needs
 * hardware counters this VM does not expose) to count instructions per function.
 *   profile sim <check_every>   Section 4 with the paper's law, 30 s, e_stop 1e-10
 *   profile tau api|proto|kernel  PROFILE_TAU evaluations of the forces through the API, the
 *                               prototype fast path, or the kernel alone
 * Built against the library, or with -DPROFILE_FM against the inline-maths prototype. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "auvpolar.h"

#define PROFILE_TAU 100000L
typedef double (*tau_loop)(long, const double *, const double *, const double *, double *, long *);
double bench_tau_api(long, const double *, const double *, const double *, double *, long *);
double bench_tau_proto(long, const double *, const double *, const double *, double *, long *);
double bench_tau_kernel(long, const double *, const double *, const double *, double *);
#ifdef PROFILE_FM
int fm_simulate(int, const double *, const double *, const double *, double, const auvpolar_sim_options *,
                double *, long, auvpolar_sim_result *);
double bench_fm_tau_api(long, const double *, const double *, const double *, double *, long *);
double bench_fm_tau_proto(long, const double *, const double *, const double *, double *, long *);
double bench_fm_tau_kernel(long, const double *, const double *, const double *, double *);
#define SIMULATE fm_simulate
#define TAU_A bench_fm_tau_api
#define TAU_B bench_fm_tau_proto
#define TAU_K bench_fm_tau_kernel
#else
#define SIMULATE auvpolar_simulate
#define TAU_A bench_tau_api
#define TAU_B bench_tau_proto
#define TAU_K bench_tau_kernel
#endif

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
  if (argc > 1 && strcmp(argv[1], "tau") == 0) {
    for (i = 0; i < PROFILE_TAU; ++i) {
      xi[5 * i] = 1.0 + (double)(i % 997);
      xi[5 * i + 1] = -3.0 + 6.0 * (double)(i % 1009) / 1009.0;
      xi[5 * i + 2] = 0.5 + 1e-3 * (double)(i % 101);
      xi[5 * i + 3] = -1.0 + 1e-3 * (double)(i % 103);
      xi[5 * i + 4] = 0.25 - 1e-3 * (double)(i % 107);
    }
    nerr = 0;
    if (argc > 2 && strcmp(argv[2], "proto") == 0) TAU_B(PROFILE_TAU, xi, p, k, acc, &nerr);
    else if (argc > 2 && strcmp(argv[2], "kernel") == 0) TAU_K(PROFILE_TAU, xi, p, k, acc);
    else TAU_A(PROFILE_TAU, xi, p, k, acc, &nerr);
    printf("tau_sum %.6e errors %ld\n", acc[0] + acc[1] + acc[2], nerr);
    return nerr != 0;
  }
  o.check_every = argc > 2 ? atoi(argv[2]) : 0;
  rc = SIMULATE(AUVPOLAR_LAW_PAPER, s0, p, k, 0.0, &o, rows, 3100, &r);
  printf("status %d steps %ld e_end %.3e\n", rc, r.n_steps, r.e_end);
  return rc;
}
