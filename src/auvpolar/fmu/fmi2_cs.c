/* FMI 2.0 co-simulation API over the FMU's model (fmu_core.h), for every law of every spec. */
#include <string.h>
#include "fmi2Functions.h"
#include "fmu_core.h"

#define NAME_MAX_LEN 255  /* the instance name kept for messages */

static fmi2Status status(int rc) { return rc == FMU_OK ? fmi2OK : rc == FMU_DISCARD ? fmi2Discard : fmi2Error; }

typedef struct {
  fmu_core core;
  fmi2CallbackFunctions cb;
  char name[NAME_MAX_LEN + 1];
} Instance;

static void log_to_master(void *env, int level, const char *msg) {
  Instance *m = (Instance *)env;
  if (m->cb.logger)
    m->cb.logger(m->cb.componentEnvironment, m->name, status(level),
                 level == FMU_DISCARD ? "logStatusDiscard" : level ? "logStatusError" : "logAll", "%s", msg);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[]) {
  Instance *m = (Instance *)c;
  (void)nCategories;
  (void)categories;
  if (!m) return fmi2Error;
  m->core.logging = loggingOn != fmi2False;
  return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
  Instance *m;
  (void)fmuResourceLocation;
  (void)visible;
  if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
  if (fmuType != fmi2CoSimulation || !fmuGUID || strcmp(fmuGUID, FMU_GUID) != 0) {
    if (functions->logger)
      functions->logger(functions->componentEnvironment, instanceName ? instanceName : "?", fmi2Error, "logStatusError",
                        fmuType != fmi2CoSimulation ? "%s is a co-simulation FMU only"
                                                    : "guid: %s expects " FMU_GUID, FMU_MODEL_IDENTIFIER);
    return NULL;
  }
  m = (Instance *)functions->allocateMemory(1, sizeof(Instance));
  if (!m) return NULL;
  memset(m, 0, sizeof *m);
  m->cb = *functions;
  if (instanceName) {
    strncpy(m->name, instanceName, NAME_MAX_LEN);
    m->name[NAME_MAX_LEN] = '\0';
  }
  fmu_core_start(&m->core, log_to_master, m, loggingOn != fmi2False);
  return m;
}

void fmi2FreeInstance(fmi2Component c) {
  Instance *m = (Instance *)c;
  if (m) m->cb.freeMemory(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
  Instance *m = (Instance *)c;
  (void)toleranceDefined;
  (void)tolerance;
  (void)stopTimeDefined;
  (void)stopTime;
  return m ? status(fmu_core_setup(&m->core, startTime)) : fmi2Error;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
  Instance *m = (Instance *)c;
  return m ? status(fmu_core_enter_init(&m->core)) : fmi2Error;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  Instance *m = (Instance *)c;
  return m ? status(fmu_core_exit_init(&m->core)) : fmi2Error;
}

fmi2Status fmi2Terminate(fmi2Component c) {
  Instance *m = (Instance *)c;
  return m ? status(fmu_core_terminate(&m->core)) : fmi2Error;
}

fmi2Status fmi2Reset(fmi2Component c) {
  Instance *m = (Instance *)c;
  if (!m) return fmi2Error;
  fmu_core_start(&m->core, log_to_master, m, m->core.logging);
  return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
  Instance *m = (Instance *)c;
  return m ? status(fmu_core_get_real(&m->core, vr, nvr, value)) : fmi2Error;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
  Instance *m = (Instance *)c;
  return m ? status(fmu_core_set_real(&m->core, vr, nvr, value)) : fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
  Instance *m = (Instance *)c;
  return m ? status(fmu_core_get_int(&m->core, vr, nvr, value)) : fmi2Error;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
  Instance *m = (Instance *)c;
  return m ? status(fmu_core_set_int(&m->core, vr, nvr, value)) : fmi2Error;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
  Instance *m = (Instance *)c;
  return m ? status(fmu_core_get_bool(&m->core, vr, nvr, value)) : fmi2Error;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
  Instance *m = (Instance *)c;
  (void)value;
  return m ? status(fmu_core_set_bool(&m->core, vr, nvr)) : fmi2Error;
}

/* No string variables. */
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
  (void)vr; (void)value; return c && nvr == 0 ? fmi2OK : fmi2Error;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
  (void)vr; (void)value; return c && nvr == 0 ? fmi2OK : fmi2Error;
}

/* Not supported (canGetAndSetFMUstate, canSerializeFMUstate, providesDirectionalDerivative and
 * canInterpolateInputs are false in modelDescription.xml). */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { (void)c; (void)s; (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
  (void)c; (void)s; (void)b; (void)n; return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
  (void)c; (void)b; (void)n; (void)s; return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
  (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
  (void)c; (void)vr; (void)nvr; (void)order; (void)value; return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
  (void)c; (void)vr; (void)nvr; (void)order; (void)value; return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
  Instance *m = (Instance *)c;
  (void)noSetFMUStatePriorToCurrentPoint;
  return m ? status(fmu_core_do_step(&m->core, currentCommunicationPoint, communicationStepSize)) : fmi2Error;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
  (void)c; (void)s; (void)value; return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
  Instance *m = (Instance *)c;
  if (!m || !value || s != fmi2LastSuccessfulTime) return fmi2Discard;
  *value = m->core.t;
  return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
  (void)c; (void)s; (void)value; return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
  Instance *m = (Instance *)c;
  if (!m || !value || s != fmi2Terminated) return fmi2Discard;
  *value = fmi2False;
  return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
  (void)c; (void)s; (void)value; return fmi2Discard;
}
