/* The FMU's model, the same for FMI 2.0 and FMI 3.0 (fmi2_cs.c, fmi3_cs.c adapt it to each API).
 *
 * Everything that depends on the spec and the law is in the two headers export-fmu writes from
 * spec.json: fmu_sizes.h (sizes, value references, ids) and fmu_model.h (start values, the
 * law's C calls; read by fmu_core.c alone). Two kinds (FMU_CLOSED_LOOP):
 *   controller   the state and the law's inputs in, tau out, evaluated when asked for (direct
 *                feedthrough): a master may call it at every stage of its own integrator;
 *   closed loop  the plant under the law integrated by the library's RK4 with the fixed step dt:
 *                a communication step h is floor(h / dt) steps of dt plus one short step.
 * Every real lives in r[] at its value reference, integers in i[], booleans in b[]. Each function
 * returns FMU_OK, or FMU_FAIL after logging why (the instance is then in the error state); a doStep
 * that would take more than FMU_MAX_STEPS_PER_DO_STEP RK4 steps returns FMU_DISCARD after logging
 * why, with nothing changed (the master may retry with a shorter communication step). */
#ifndef FMU_CORE_H
#define FMU_CORE_H
#include <stddef.h>
#include "fmu_sizes.h"

enum { FMU_OK = 0, FMU_FAIL = 1, FMU_DISCARD = 2 };   /* return codes, and the log's levels (FMU_OK: info) */
enum { FMU_ST_INSTANTIATED, FMU_ST_INITIALIZATION, FMU_ST_STEPPING, FMU_ST_TERMINATED, FMU_ST_ERROR };

typedef void (*fmu_log_fn)(void *env, int level, const char *msg);   /* level: FMU_OK, FMU_FAIL, FMU_DISCARD */

typedef struct {
  double r[FMU_NR];
  int b[FMU_NB + 1];          /* + 1: no zero-length array when a kind has no boolean */
  int i[FMU_NI + 1];          /* the same for integers */
  double t;                   /* the last communication point reached */
  long n_steps;               /* RK4 steps since initialization: the step-doubling check's clock */
  int state;
  int tau_stale;              /* an input changed since tau was last evaluated */
  int logging;
  fmu_log_fn log;
  void *env;                  /* the adapter's, handed back to log */
} fmu_core;

void fmu_core_start(fmu_core *m, fmu_log_fn log, void *env, int logging);   /* start values, instantiated */
void fmu_core_say(fmu_core *m, int level, const char *fmt, ...);
int fmu_core_setup(fmu_core *m, double start_time);
int fmu_core_enter_init(fmu_core *m);
int fmu_core_exit_init(fmu_core *m);
int fmu_core_terminate(fmu_core *m);
int fmu_core_get_real(fmu_core *m, const unsigned *vr, size_t n, double *value);
int fmu_core_set_real(fmu_core *m, const unsigned *vr, size_t n, const double *value);
int fmu_core_get_int(fmu_core *m, const unsigned *vr, size_t n, int *value);
int fmu_core_set_int(fmu_core *m, const unsigned *vr, size_t n, const int *value);
int fmu_core_get_bool(fmu_core *m, const unsigned *vr, size_t n, int *value);
int fmu_core_set_bool(fmu_core *m, const unsigned *vr, size_t n);
int fmu_core_do_step(fmu_core *m, double t, double h);
#endif
