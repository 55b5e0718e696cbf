/* The FMI 3.0 interface of the airship FMU (model exchange and/or co-simulation, as
 * airship_config.h says; no scheduled execution). The FMI types are declared here, by their
 * definition in the FMI 3.0 standard (section 2.2), so the FMU builds from these sources alone:
 *
 *     cc -O1 -fPIC -shared -fvisibility=hidden airship_fmi3.c -o <modelIdentifier>.so -lm
 */

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "airship_core.c"

#if defined(_WIN32)
#define FMI3_EXPORT __declspec(dllexport)
#else
#define FMI3_EXPORT __attribute__((visibility("default")))
#endif

typedef void* fmi3Instance;
typedef void* fmi3InstanceEnvironment;
typedef void* fmi3FMUState;
typedef uint32_t fmi3ValueReference;
typedef float fmi3Float32;
typedef double fmi3Float64;
typedef int8_t fmi3Int8;
typedef uint8_t fmi3UInt8;
typedef int16_t fmi3Int16;
typedef uint16_t fmi3UInt16;
typedef int32_t fmi3Int32;
typedef uint32_t fmi3UInt32;
typedef int64_t fmi3Int64;
typedef uint64_t fmi3UInt64;
typedef bool fmi3Boolean;
typedef char fmi3Char;
typedef const fmi3Char* fmi3String;
typedef uint8_t fmi3Byte;
typedef const fmi3Byte* fmi3Binary;
typedef bool fmi3Clock;

typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef enum {
    fmi3Independent,
    fmi3Constant,
    fmi3Fixed,
    fmi3Tunable,
    fmi3Discrete,
    fmi3Dependent
} fmi3DependencyKind;
typedef enum {
    fmi3IntervalNotYetKnown,
    fmi3IntervalUnchanged,
    fmi3IntervalChanged
} fmi3IntervalQualifier;

typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment, fmi3Status, fmi3String,
                                       fmi3String);
typedef void (*fmi3ClockUpdateCallback)(fmi3InstanceEnvironment);
typedef void (*fmi3IntermediateUpdateCallback)(fmi3InstanceEnvironment, fmi3Float64, fmi3Boolean,
                                               fmi3Boolean, fmi3Boolean, fmi3Boolean,
                                               fmi3Boolean*, fmi3Float64*);
typedef void (*fmi3LockPreemptionCallback)(void);
typedef void (*fmi3UnlockPreemptionCallback)(void);

typedef struct {
    AirshipCore core;
    fmi3LogMessageCallback log;
    fmi3InstanceEnvironment environment;
    int logging;
} Instance;

static void log_message(Instance* inst, fmi3Status status, const char* category,
                        const char* message) {
    if (inst == NULL || inst->log == NULL) return;
    if (status == fmi3OK && !inst->logging) return;
    inst->log(inst->environment, status, category, message);
}

static fmi3Status result(Instance* inst, int status, const char* function) {
    char message[256];
    if (status == CORE_OK) return fmi3OK;
    snprintf(message, sizeof message, "%s: %s", function, core_message(status));
    log_message(inst, status == CORE_EVAL_FAILED ? fmi3Discard : fmi3Error, "logStatusError",
                message);
    return status == CORE_EVAL_FAILED ? fmi3Discard : fmi3Error;
}

static fmi3Status unsupported(fmi3Instance instance, const char* function) {
    char message[256];
    snprintf(message, sizeof message, "%s is not supported by this FMU", function);
    log_message((Instance*)instance, fmi3Error, "logStatusError", message);
    return fmi3Error;
}

static Instance* instantiate(fmi3String token, fmi3Boolean loggingOn,
                             fmi3InstanceEnvironment environment, fmi3LogMessageCallback log,
                             int supported) {
    Instance* inst = (Instance*)calloc(1, sizeof(Instance));
    if (inst == NULL) return NULL;
    inst->log = log;
    inst->environment = environment;
    inst->logging = loggingOn;
    if (!supported || token == NULL || strcmp(token, AIRSHIP_TOKEN) != 0) {
        log_message(inst, fmi3Error, "logStatusError",
                    supported ? "instantiate: the instantiation token does not match "
                                "modelDescription.xml"
                              : "instantiate: this FMU does not provide that interface type");
        free(inst);
        return NULL;
    }
    core_reset(&inst->core);
    return inst;
}

/* ------------------------------------------------------------------ common functions */
FMI3_EXPORT const char* fmi3GetVersion(void) { return "3.0"; }

FMI3_EXPORT fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn,
                                           size_t nCategories, const fmi3String categories[]) {
    (void)nCategories;
    (void)categories;
    ((Instance*)instance)->logging = loggingOn;
    return fmi3OK;
}

FMI3_EXPORT fmi3Instance fmi3InstantiateModelExchange(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage) {
    (void)instanceName;
    (void)resourcePath;
    (void)visible;
    return instantiate(instantiationToken, loggingOn, instanceEnvironment, logMessage,
                       AIRSHIP_ME);
}

FMI3_EXPORT fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)instanceName;
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    /* the FMU has no events: event mode is never needed */
    return instantiate(instantiationToken, loggingOn, instanceEnvironment, logMessage,
                       AIRSHIP_CS && !eventModeUsed);
}

FMI3_EXPORT fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName;
    (void)resourcePath;
    (void)visible;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    return instantiate(instantiationToken, loggingOn, instanceEnvironment, logMessage, 0);
}

FMI3_EXPORT void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

FMI3_EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance instance,
                                                   fmi3Boolean toleranceDefined,
                                                   fmi3Float64 tolerance, fmi3Float64 startTime,
                                                   fmi3Boolean stopTimeDefined,
                                                   fmi3Float64 stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    ((Instance*)instance)->core.s.time = startTime;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Instance* inst = (Instance*)instance;
    return result(inst, core_update(&inst->core), "fmi3ExitInitializationMode");
}

FMI3_EXPORT fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    (void)instance;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3Terminate(fmi3Instance instance) {
    (void)instance;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3Reset(fmi3Instance instance) {
    core_reset(&((Instance*)instance)->core);
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3GetFloat64(fmi3Instance instance,
                                      const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, fmi3Float64 values[],
                                      size_t nValues) {
    Instance* inst = (Instance*)instance;
    if (nValues < nValueReferences) return unsupported(instance, "fmi3GetFloat64: nValues too small");
    for (size_t i = 0; i < nValueReferences; i++) {
        int status = core_get(&inst->core, valueReferences[i], &values[i]);
        if (status != CORE_OK) return result(inst, status, "fmi3GetFloat64");
    }
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3SetFloat64(fmi3Instance instance,
                                      const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, const fmi3Float64 values[],
                                      size_t nValues) {
    Instance* inst = (Instance*)instance;
    if (nValues < nValueReferences) return unsupported(instance, "fmi3SetFloat64: nValues too small");
    for (size_t i = 0; i < nValueReferences; i++) {
        int status = core_set(&inst->core, valueReferences[i], values[i]);
        if (status != CORE_OK) return result(inst, status, "fmi3SetFloat64");
    }
    return fmi3OK;
}

/* Every variable is a Float64: the getters and setters of the other types have nothing to do. */
#define NO_VARIABLES_OF_TYPE(getter, setter, type)                                            \
    FMI3_EXPORT fmi3Status getter(fmi3Instance instance, const fmi3ValueReference vr[],       \
                                  size_t nvr, type values[], size_t nValues) {                \
        (void)vr;                                                                             \
        (void)values;                                                                         \
        (void)nValues;                                                                        \
        return nvr ? unsupported(instance, #getter " (no variables of this type)") : fmi3OK;  \
    }                                                                                         \
    FMI3_EXPORT fmi3Status setter(fmi3Instance instance, const fmi3ValueReference vr[],       \
                                  size_t nvr, const type values[], size_t nValues) {          \
        (void)vr;                                                                             \
        (void)values;                                                                         \
        (void)nValues;                                                                        \
        return nvr ? unsupported(instance, #setter " (no variables of this type)") : fmi3OK;  \
    }

NO_VARIABLES_OF_TYPE(fmi3GetFloat32, fmi3SetFloat32, fmi3Float32)
NO_VARIABLES_OF_TYPE(fmi3GetInt8, fmi3SetInt8, fmi3Int8)
NO_VARIABLES_OF_TYPE(fmi3GetUInt8, fmi3SetUInt8, fmi3UInt8)
NO_VARIABLES_OF_TYPE(fmi3GetInt16, fmi3SetInt16, fmi3Int16)
NO_VARIABLES_OF_TYPE(fmi3GetUInt16, fmi3SetUInt16, fmi3UInt16)
NO_VARIABLES_OF_TYPE(fmi3GetInt32, fmi3SetInt32, fmi3Int32)
NO_VARIABLES_OF_TYPE(fmi3GetUInt32, fmi3SetUInt32, fmi3UInt32)
NO_VARIABLES_OF_TYPE(fmi3GetInt64, fmi3SetInt64, fmi3Int64)
NO_VARIABLES_OF_TYPE(fmi3GetUInt64, fmi3SetUInt64, fmi3UInt64)
NO_VARIABLES_OF_TYPE(fmi3GetBoolean, fmi3SetBoolean, fmi3Boolean)
NO_VARIABLES_OF_TYPE(fmi3GetString, fmi3SetString, fmi3String)

FMI3_EXPORT fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[],
                                     size_t nvr, size_t valueSizes[], fmi3Binary values[],
                                     size_t nValues) {
    (void)vr;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return nvr ? unsupported(instance, "fmi3GetBinary (no Binary variables)") : fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[],
                                     size_t nvr, const size_t valueSizes[],
                                     const fmi3Binary values[], size_t nValues) {
    (void)vr;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return nvr ? unsupported(instance, "fmi3SetBinary (no Binary variables)") : fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, fmi3Clock values[]) {
    (void)vr;
    (void)values;
    return nvr ? unsupported(instance, "fmi3GetClock (no clocks)") : fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Clock values[]) {
    (void)vr;
    (void)values;
    return nvr ? unsupported(instance, "fmi3SetClock (no clocks)") : fmi3OK;
}

/* Dependencies: not given in modelDescription.xml (every unknown may depend on every known). */
FMI3_EXPORT fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                                           fmi3ValueReference valueReference,
                                                           size_t* nDependencies) {
    (void)valueReference;
    (void)nDependencies;
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies");
}

FMI3_EXPORT fmi3Status fmi3GetVariableDependencies(fmi3Instance instance,
                                                   fmi3ValueReference dependent,
                                                   size_t elementIndicesOfDependent[],
                                                   fmi3ValueReference independents[],
                                                   size_t elementIndicesOfIndependents[],
                                                   fmi3DependencyKind dependencyKinds[],
                                                   size_t nDependencies) {
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return unsupported(instance, "fmi3GetVariableDependencies");
}

FMI3_EXPORT fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState* FMUState) {
    AirshipValues* saved = core_save(&((Instance*)instance)->core, (AirshipValues*)*FMUState);
    if (saved == NULL) return unsupported(instance, "fmi3GetFMUState (out of memory)");
    *FMUState = saved;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    if (FMUState == NULL) return unsupported(instance, "fmi3SetFMUState with no state");
    core_restore(&((Instance*)instance)->core, (const AirshipValues*)FMUState);
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState* FMUState) {
    (void)instance;
    free(*FMUState);
    *FMUState = NULL;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
                                                  size_t* size) {
    (void)instance;
    (void)FMUState;
    *size = SERIALIZED_SIZE;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                             fmi3Byte serializedState[], size_t size) {
    int status = core_serialize((const AirshipValues*)FMUState, serializedState, size);
    return result((Instance*)instance, status, "fmi3SerializeFMUState");
}

FMI3_EXPORT fmi3Status fmi3DeserializeFMUState(fmi3Instance instance,
                                               const fmi3Byte serializedState[], size_t size,
                                               fmi3FMUState* FMUState) {
    AirshipValues* s = *FMUState ? (AirshipValues*)*FMUState
                                 : (AirshipValues*)malloc(sizeof(AirshipValues));
    if (s == NULL) return unsupported(instance, "fmi3DeserializeFMUState (out of memory)");
    int status = core_deserialize(serializedState, size, s);
    if (status != CORE_OK) {
        if (*FMUState == NULL) free(s);
        return result((Instance*)instance, status, "fmi3DeserializeFMUState");
    }
    *FMUState = s;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance,
                                                    const fmi3ValueReference unknowns[],
                                                    size_t nUnknowns,
                                                    const fmi3ValueReference knowns[],
                                                    size_t nKnowns, const fmi3Float64 seed[],
                                                    size_t nSeed, fmi3Float64 sensitivity[],
                                                    size_t nSensitivity) {
    Instance* inst = (Instance*)instance;
    if (nSeed != nKnowns || nSensitivity != nUnknowns)
        return unsupported(instance, "fmi3GetDirectionalDerivative with arrays (scalars only)");
    int status = core_directional(&inst->core, unknowns, nUnknowns, knowns, nKnowns, seed,
                                  sensitivity);
    return result(inst, status, "fmi3GetDirectionalDerivative");
}

FMI3_EXPORT fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance,
                                                const fmi3ValueReference unknowns[],
                                                size_t nUnknowns,
                                                const fmi3ValueReference knowns[],
                                                size_t nKnowns, const fmi3Float64 seed[],
                                                size_t nSeed, fmi3Float64 sensitivity[],
                                                size_t nSensitivity) {
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return unsupported(instance, "fmi3GetAdjointDerivative");
}

FMI3_EXPORT fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterConfigurationMode (no structural parameters)");
}

FMI3_EXPORT fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3ExitConfigurationMode (no structural parameters)");
}

/* Clocks: the FMU has none. */
FMI3_EXPORT fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance,
                                              const fmi3ValueReference vr[], size_t nvr,
                                              fmi3Float64 intervals[],
                                              fmi3IntervalQualifier qualifiers[]) {
    (void)vr;
    (void)nvr;
    (void)intervals;
    (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalDecimal (no clocks)");
}

FMI3_EXPORT fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                               const fmi3ValueReference vr[], size_t nvr,
                                               fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                               fmi3IntervalQualifier qualifiers[]) {
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalFraction (no clocks)");
}

FMI3_EXPORT fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                           size_t nvr, fmi3Float64 shifts[]) {
    (void)vr;
    (void)nvr;
    (void)shifts;
    return unsupported(instance, "fmi3GetShiftDecimal (no clocks)");
}

FMI3_EXPORT fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                            size_t nvr, fmi3UInt64 counters[],
                                            fmi3UInt64 resolutions[]) {
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3GetShiftFraction (no clocks)");
}

FMI3_EXPORT fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance,
                                              const fmi3ValueReference vr[], size_t nvr,
                                              const fmi3Float64 intervals[]) {
    (void)vr;
    (void)nvr;
    (void)intervals;
    return unsupported(instance, "fmi3SetIntervalDecimal (no clocks)");
}

FMI3_EXPORT fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                               const fmi3ValueReference vr[], size_t nvr,
                                               const fmi3UInt64 counters[],
                                               const fmi3UInt64 resolutions[]) {
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3SetIntervalFraction (no clocks)");
}

FMI3_EXPORT fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                           size_t nvr, const fmi3Float64 shifts[]) {
    (void)vr;
    (void)nvr;
    (void)shifts;
    return unsupported(instance, "fmi3SetShiftDecimal (no clocks)");
}

FMI3_EXPORT fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                            size_t nvr, const fmi3UInt64 counters[],
                                            const fmi3UInt64 resolutions[]) {
    (void)vr;
    (void)nvr;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3SetShiftFraction (no clocks)");
}

FMI3_EXPORT fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    (void)instance;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance,
                                                fmi3Boolean* discreteStatesNeedUpdate,
                                                fmi3Boolean* terminateSimulation,
                                                fmi3Boolean* nominalsOfContinuousStatesChanged,
                                                fmi3Boolean* valuesOfContinuousStatesChanged,
                                                fmi3Boolean* nextEventTimeDefined,
                                                fmi3Float64* nextEventTime) {
    (void)instance;
    *discreteStatesNeedUpdate = false;
    *terminateSimulation = false;
    *nominalsOfContinuousStatesChanged = false;
    *valuesOfContinuousStatesChanged = false;
    *nextEventTimeDefined = false;
    *nextEventTime = 0.0;
    return fmi3OK;
}

/* ------------------------------------------------------------------ model exchange */
FMI3_EXPORT fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    (void)instance;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                                   fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi3Boolean* enterEventMode,
                                                   fmi3Boolean* terminateSimulation) {
    (void)instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = false;
    *terminateSimulation = false;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    ((Instance*)instance)->core.s.time = time;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3SetContinuousStates(fmi3Instance instance,
                                               const fmi3Float64 continuousStates[],
                                               size_t nContinuousStates) {
    Instance* inst = (Instance*)instance;
    if (nContinuousStates != NX)
        return unsupported(instance, "fmi3SetContinuousStates with a wrong number of states");
    memcpy(inst->core.s.x, continuousStates, sizeof inst->core.s.x);
    inst->core.fresh = 0;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance,
                                                         fmi3Float64 derivatives[],
                                                         size_t nContinuousStates) {
    Instance* inst = (Instance*)instance;
    if (nContinuousStates != NX)
        return unsupported(instance, "fmi3GetContinuousStateDerivatives: wrong number of states");
    int status = core_update(&inst->core);
    if (status != CORE_OK) return result(inst, status, "fmi3GetContinuousStateDerivatives");
    memcpy(derivatives, inst->core.xdot, sizeof inst->core.xdot);
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3GetEventIndicators(fmi3Instance instance,
                                              fmi3Float64 eventIndicators[],
                                              size_t nEventIndicators) {
    (void)eventIndicators;
    return nEventIndicators ? unsupported(instance, "fmi3GetEventIndicators (none)") : fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3GetContinuousStates(fmi3Instance instance,
                                               fmi3Float64 continuousStates[],
                                               size_t nContinuousStates) {
    Instance* inst = (Instance*)instance;
    if (nContinuousStates != NX)
        return unsupported(instance, "fmi3GetContinuousStates with a wrong number of states");
    memcpy(continuousStates, inst->core.s.x, sizeof inst->core.s.x);
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance,
                                                         fmi3Float64 nominals[],
                                                         size_t nContinuousStates) {
    if (nContinuousStates != NX)
        return unsupported(instance, "fmi3GetNominalsOfContinuousStates: wrong size");
    for (size_t i = 0; i < nContinuousStates; i++) nominals[i] = 1.0;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance,
                                                      size_t* nEventIndicators) {
    (void)instance;
    *nEventIndicators = 0;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance,
                                                       size_t* nContinuousStates) {
    (void)instance;
    *nContinuousStates = NX;
    return fmi3OK;
}

/* ------------------------------------------------------------------ co-simulation */
FMI3_EXPORT fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    (void)instance;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                                const fmi3ValueReference valueReferences[],
                                                size_t nValueReferences, const fmi3Int32 orders[],
                                                fmi3Float64 values[], size_t nValues) {
    (void)valueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    return nValueReferences ? unsupported(instance, "fmi3GetOutputDerivatives") : fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                                  fmi3Float64 communicationStepSize,
                                  fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                  fmi3Boolean* eventHandlingNeeded,
                                  fmi3Boolean* terminateSimulation, fmi3Boolean* earlyReturn,
                                  fmi3Float64* lastSuccessfulTime) {
    Instance* inst = (Instance*)instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    *eventHandlingNeeded = false;
    *terminateSimulation = false;
    *earlyReturn = false;
    if (!(communicationStepSize > 0.0))
        return unsupported(instance, "fmi3DoStep with a communication step size <= 0");
    inst->core.s.time = currentCommunicationPoint;
    int status = core_rk4(&inst->core, communicationStepSize);
    *lastSuccessfulTime = inst->core.s.time;
    return result(inst, status, "fmi3DoStep");
}

/* ------------------------------------------------------------------ scheduled execution */
FMI3_EXPORT fmi3Status fmi3ActivateModelPartition(fmi3Instance instance,
                                                  fmi3ValueReference clockReference,
                                                  fmi3Float64 activationTime) {
    (void)clockReference;
    (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition (no scheduled execution)");
}
