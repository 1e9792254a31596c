/* @BANNER@ */
/* Section 4 of the paper with each law: 30 s of RK4 at dt = 1e-3 from the printed initial
 * values, the final state printed. Build with `make` in this folder. */
#include <stdio.h>
#include <stdlib.h>
#include "auvpolar.h"

int main(void) {
  static const char *names[3] = {"paper", "corrected", "cartesian"};
  const auvpolar_real p[6] = {@P@};
  const auvpolar_real k[5] = {@K@};
  const auvpolar_real s0[6] = {@S0@};
  auvpolar_sim_options opt;
  auvpolar_sim_result res;
  double *rows;
  long n;
  int law, rc;
  opt.t_final = 30.0; opt.dt = 1e-3; opt.sample_dt = 0.01;
  opt.e_stop = 1e-9 < AUVPOLAR_E_MIN ? AUVPOLAR_E_MIN : 1e-9;  /* float builds stop earlier */
  opt.check_every = 10; opt.check_rtol = 1e-6;
  n = auvpolar_max_samples(&opt);
  rows = malloc(sizeof(double) * 7 * (size_t)n);
  if (!rows) return 1;
  for (law = 0; law < 3; ++law) {
    const double *last;
    rc = auvpolar_simulate(law, s0, p, k, 0.0, &opt, rows, n, &res);
    last = rows + 7 * (res.n_samples - 1);
    printf("%-9s status=%d (%s) t=%.4f e=%.6e arrived=%d\n", names[law], rc, auvpolar_strerror(rc),
           res.t_end, res.e_end, res.arrived);
    printf("          s = (%.9e, %.9e, %.9e, %.9e, %.9e, %.9e)\n", last[1], last[2], last[3], last[4], last[5], last[6]);
  }
  free(rows);
  return 0;
}
