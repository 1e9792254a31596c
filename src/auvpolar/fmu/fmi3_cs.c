/* FMI 3.0 co-simulation API over the FMU's model (fmu_core.h), for every law of every spec.
 *
 * Value references are unique over all types, as FMI 3.0 wants: the model's Float64 variables
 * first (0 .. FMU_NR - 1), then its Int32 (FMU_NR ..), then its Booleans (FMU_NR + FMU_NI ..).
 * Co-simulation only, without event mode, clocks, FMU states or derivatives: the functions of
 * those interfaces return fmi3Error (or NULL) as modelDescription.xml declares them absent. */
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"
#include "fmu_core.h"

#define NAME_MAX_LEN 255  /* the instance name kept for messages */
#define VR_INT0 FMU_NR
#define VR_BOOL0 (FMU_NR + FMU_NI)

typedef struct {
  fmu_core core;
  fmi3InstanceEnvironment env;
  fmi3LogMessageCallback log;
  char name[NAME_MAX_LEN + 1];
} Instance;

static fmi3Status status(int rc) { return rc == FMU_OK ? fmi3OK : rc == FMU_DISCARD ? fmi3Discard : fmi3Error; }

static void log_to_master(void *env, int level, const char *msg) {
  Instance *m = (Instance *)env;
  if (m->log)
    m->log(m->env, status(level), level == FMU_DISCARD ? "logStatusDiscard" : level ? "logStatusError" : "logAll", msg);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[]) {
  Instance *m = (Instance *)instance;
  (void)nCategories;
  (void)categories;
  if (!m) return fmi3Error;
  m->core.logging = loggingOn;
  return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                         fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
  Instance *m;
  (void)resourcePath; (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
  (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
  if (!instantiationToken || strcmp(instantiationToken, FMU_GUID) != 0 || eventModeUsed) {
    if (logMessage)
      logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                 eventModeUsed ? FMU_MODEL_IDENTIFIER " has no event mode"
                               : "instantiationToken: " FMU_MODEL_IDENTIFIER " expects " FMU_GUID);
    return NULL;
  }
  m = (Instance *)calloc(1, sizeof(Instance));
  if (!m) return NULL;
  m->env = instanceEnvironment;
  m->log = logMessage;
  if (instanceName) {
    strncpy(m->name, instanceName, NAME_MAX_LEN);
    m->name[NAME_MAX_LEN] = '\0';
  }
  fmu_core_start(&m->core, log_to_master, m, loggingOn);
  return m;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
  Instance *m = (Instance *)instance;
  (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
  if (!m || fmu_core_setup(&m->core, startTime)) return fmi3Error;
  return status(fmu_core_enter_init(&m->core));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
  Instance *m = (Instance *)instance;
  return m ? status(fmu_core_exit_init(&m->core)) : fmi3Error;
}

/* Without event mode the instance is in step mode from initialization on. */
fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
  Instance *m = (Instance *)instance;
  return m && m->core.state == FMU_ST_STEPPING ? fmi3OK : fmi3Error;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
  Instance *m = (Instance *)instance;
  return m ? status(fmu_core_terminate(&m->core)) : fmi3Error;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
  Instance *m = (Instance *)instance;
  if (!m) return fmi3Error;
  fmu_core_start(&m->core, log_to_master, m, m->core.logging);
  return fmi3OK;
}

/* Scalars only: one value per value reference. */
static int scalars(Instance *m, size_t nvr, size_t nv) {
  if (nvr == nv) return 0;
  fmu_core_say(&m->core, 1, "nValues = %lu for %lu value references: every variable is a scalar",
               (unsigned long)nv, (unsigned long)nvr);
  m->core.state = FMU_ST_ERROR;
  return 1;
}

/* The value reference vr of FMI 3.0 as the model's index among the variables of its type. */
static int local(Instance *m, fmi3ValueReference vr, unsigned first, unsigned count, unsigned *out) {
  if (vr >= first && vr - first < count) {
    *out = vr - first;
    return 0;
  }
  fmu_core_say(&m->core, 1, "value reference %u: not a variable of this type", (unsigned)vr);
  m->core.state = FMU_ST_ERROR;
  return 1;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
  Instance *m = (Instance *)instance;
  if (!m || scalars(m, nValueReferences, nValues)) return fmi3Error;
  return status(fmu_core_get_real(&m->core, valueReferences, nValueReferences, values));
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
  Instance *m = (Instance *)instance;
  if (!m || scalars(m, nValueReferences, nValues)) return fmi3Error;
  return status(fmu_core_set_real(&m->core, valueReferences, nValueReferences, values));
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues) {
  Instance *m = (Instance *)instance;
  size_t i;
  if (!m || scalars(m, nValueReferences, nValues)) return fmi3Error;
  for (i = 0; i < nValueReferences; ++i) {
    unsigned vr;
    int value;
    if (local(m, valueReferences[i], VR_INT0, FMU_NI, &vr) || fmu_core_get_int(&m->core, &vr, 1, &value)) return fmi3Error;
    values[i] = value;
  }
  return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues) {
  Instance *m = (Instance *)instance;
  size_t i;
  if (!m || scalars(m, nValueReferences, nValues)) return fmi3Error;
  for (i = 0; i < nValueReferences; ++i) {
    unsigned vr;
    int value = values[i];
    if (local(m, valueReferences[i], VR_INT0, FMU_NI, &vr) || fmu_core_set_int(&m->core, &vr, 1, &value)) return fmi3Error;
  }
  return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues) {
  Instance *m = (Instance *)instance;
  size_t i;
  if (!m || scalars(m, nValueReferences, nValues)) return fmi3Error;
  for (i = 0; i < nValueReferences; ++i) {
    unsigned vr;
    int value;
    if (local(m, valueReferences[i], VR_BOOL0, FMU_NB, &vr) || fmu_core_get_bool(&m->core, &vr, 1, &value)) return fmi3Error;
    values[i] = value != 0;
  }
  return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Boolean values[], size_t nValues) {
  Instance *m = (Instance *)instance;
  size_t i;
  (void)values;
  if (!m || scalars(m, nValueReferences, nValues)) return fmi3Error;
  for (i = 0; i < nValueReferences; ++i) {
    unsigned vr;
    if (local(m, valueReferences[i], VR_BOOL0, FMU_NB, &vr) || fmu_core_set_bool(&m->core, &vr, 1)) return fmi3Error;
  }
  return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
  Instance *m = (Instance *)instance;
  int rc;
  (void)noSetFMUStatePriorToCurrentPoint;
  if (!m || !eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime) return fmi3Error;
  rc = fmu_core_do_step(&m->core, currentCommunicationPoint, communicationStepSize);
  *eventHandlingNeeded = fmi3False;
  *terminateSimulation = fmi3False;
  *earlyReturn = fmi3False;
  *lastSuccessfulTime = m->core.t;
  return status(rc);
}

/* The interfaces this FMU does not have (model exchange, scheduled execution, event mode, clocks,
 * FMU states, derivatives), and the variable types it has none of: no value references accepted. */
fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage) {
  (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn; (void)instanceEnvironment; (void)logMessage;
  return NULL;
}
fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
  (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn; (void)instanceEnvironment; (void)logMessage; (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
  return NULL;
}
fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
  (void)instance;
  return fmi3Error;
}
fmi3Status fmi3GetFloat32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float32 values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Int8 values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetUInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt8 values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Int16 values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetUInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt16 values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetUInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt32 values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Int64 values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3String values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, size_t valueSizes[], fmi3Binary values[], size_t nValues) {
  (void)valueReferences; (void)valueSizes; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Clock values[]) {
  (void)valueReferences; (void)values;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetFloat32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float32 values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int8 values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetUInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt8 values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int16 values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetUInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt16 values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetUInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt32 values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int64 values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt64 values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3String values[], size_t nValues) {
  (void)valueReferences; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
  (void)valueReferences; (void)valueSizes; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Clock values[]) {
  (void)valueReferences; (void)values;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference, size_t* nDependencies) {
  (void)instance; (void)valueReference; (void)nDependencies;
  return fmi3Error;
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[], fmi3ValueReference independents[], size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
  (void)instance; (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
  return fmi3Error;
}
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState* FMUState) {
  (void)instance; (void)FMUState;
  return fmi3Error;
}
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
  (void)instance; (void)FMUState;
  return fmi3Error;
}
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState* FMUState) {
  (void)instance; (void)FMUState;
  return fmi3Error;
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t* size) {
  (void)instance; (void)FMUState; (void)size;
  return fmi3Error;
}
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size) {
  (void)instance; (void)FMUState; (void)serializedState; (void)size;
  return fmi3Error;
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size, fmi3FMUState* FMUState) {
  (void)instance; (void)serializedState; (void)size; (void)FMUState;
  return fmi3Error;
}
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
  (void)instance; (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity; (void)nSensitivity;
  return fmi3Error;
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
  (void)instance; (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity; (void)nSensitivity;
  return fmi3Error;
}
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
  (void)instance;
  return fmi3Error;
}
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
  (void)instance;
  return fmi3Error;
}
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
  (void)valueReferences; (void)intervals; (void)qualifiers;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
  (void)valueReferences; (void)counters; (void)resolutions; (void)qualifiers;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float64 shifts[]) {
  (void)valueReferences; (void)shifts;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
  (void)valueReferences; (void)counters; (void)resolutions;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float64 intervals[]) {
  (void)valueReferences; (void)intervals;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
  (void)valueReferences; (void)counters; (void)resolutions;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float64 shifts[]) {
  (void)valueReferences; (void)shifts;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
  (void)valueReferences; (void)counters; (void)resolutions;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
  (void)instance;
  return fmi3Error;
}
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean* discreteStatesNeedUpdate, fmi3Boolean* terminateSimulation, fmi3Boolean* nominalsOfContinuousStatesChanged, fmi3Boolean* valuesOfContinuousStatesChanged, fmi3Boolean* nextEventTimeDefined, fmi3Float64* nextEventTime) {
  (void)instance; (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged; (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
  return fmi3Error;
}
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
  (void)instance;
  return fmi3Error;
}
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean* enterEventMode, fmi3Boolean* terminateSimulation) {
  (void)instance; (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
  return fmi3Error;
}
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
  (void)instance; (void)time;
  return fmi3Error;
}
fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[], size_t nContinuousStates) {
  (void)instance; (void)continuousStates; (void)nContinuousStates;
  return fmi3Error;
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t nContinuousStates) {
  (void)instance; (void)derivatives; (void)nContinuousStates;
  return fmi3Error;
}
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
  (void)instance; (void)eventIndicators; (void)nEventIndicators;
  return fmi3Error;
}
fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
  (void)instance; (void)continuousStates; (void)nContinuousStates;
  return fmi3Error;
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates) {
  (void)instance; (void)nominals; (void)nContinuousStates;
  return fmi3Error;
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t* nEventIndicators) {
  (void)instance; (void)nEventIndicators;
  return fmi3Error;
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t* nContinuousStates) {
  (void)instance; (void)nContinuousStates;
  return fmi3Error;
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
  (void)valueReferences; (void)orders; (void)values; (void)nValues;
  return instance && nValueReferences == 0 ? fmi3OK : fmi3Error;
}
fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime) {
  (void)instance; (void)clockReference; (void)activationTime;
  return fmi3Error;
}
