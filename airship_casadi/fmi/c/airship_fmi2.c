/* The FMI 2.0 interface of the airship FMU (model exchange and/or co-simulation, as
 * airship_config.h says). The FMI types are declared here, by their definition in the FMI 2.0
 * standard (section 2.1), so the FMU builds from these sources alone:
 *
 *     cc -O1 -fPIC -shared -fvisibility=hidden airship_fmi2.c -o <modelIdentifier>.so -lm
 */

#include <stddef.h>
#include <stdio.h>

#include "airship_core.c"

#if defined(_WIN32)
#define FMI2_EXPORT __declspec(dllexport)
#else
#define FMI2_EXPORT __attribute__((visibility("default")))
#endif

typedef void* fmi2Component;
typedef void* fmi2ComponentEnvironment;
typedef void* fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char* fmi2String;
typedef char fmi2Byte;

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum {
    fmi2DoStepStatus,
    fmi2PendingStatus,
    fmi2LastSuccessfulTime,
    fmi2Terminated
} fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef void* (*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void*);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);

typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocateMemory;
    fmi2CallbackFreeMemory freeMemory;
    fmi2StepFinished stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef struct {
    fmi2Boolean newDiscreteStatesNeeded;
    fmi2Boolean terminateSimulation;
    fmi2Boolean nominalsOfContinuousStatesChanged;
    fmi2Boolean valuesOfContinuousStatesChanged;
    fmi2Boolean nextEventTimeDefined;
    fmi2Real nextEventTime;
} fmi2EventInfo;

typedef struct {
    AirshipCore core;
    fmi2CallbackFunctions callbacks;
    char name[128];
    fmi2Type type;
    int logging;
} Instance;

static void log_message(Instance* inst, fmi2Status status, const char* category,
                        const char* message) {
    if (inst == NULL || inst->callbacks.logger == NULL) return;
    if (status == fmi2OK && !inst->logging) return;
    inst->callbacks.logger(inst->callbacks.componentEnvironment, inst->name, status, category,
                           "%s", message);
}

/* The fmi2Status of a core status, logging the failure. */
static fmi2Status result(Instance* inst, int status, const char* function) {
    char message[256];
    if (status == CORE_OK) return fmi2OK;
    snprintf(message, sizeof message, "%s: %s", function, core_message(status));
    log_message(inst, status == CORE_EVAL_FAILED ? fmi2Discard : fmi2Error, "logStatusError",
                message);
    return status == CORE_EVAL_FAILED ? fmi2Discard : fmi2Error;
}

static fmi2Status unsupported(fmi2Component c, const char* function) {
    char message[256];
    snprintf(message, sizeof message, "%s is not supported by this FMU", function);
    log_message((Instance*)c, fmi2Error, "logStatusError", message);
    return fmi2Error;
}

/* ------------------------------------------------------------------ common functions */
FMI2_EXPORT const char* fmi2GetTypesPlatform(void) { return "default"; }

FMI2_EXPORT const char* fmi2GetVersion(void) { return "2.0"; }

FMI2_EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn,
                                           size_t nCategories, const fmi2String categories[]) {
    (void)nCategories;
    (void)categories;
    ((Instance*)c)->logging = loggingOn;
    return fmi2OK;
}

FMI2_EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions* functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    int supported = (fmuType == fmi2ModelExchange && AIRSHIP_ME) ||
                    (fmuType == fmi2CoSimulation && AIRSHIP_CS);
    Instance* inst = (Instance*)calloc(1, sizeof(Instance));
    if (inst == NULL) return NULL;
    if (functions != NULL) inst->callbacks = *functions;
    snprintf(inst->name, sizeof inst->name, "%s", instanceName ? instanceName : "airship");
    inst->type = fmuType;
    inst->logging = loggingOn;
    if (!supported || fmuGUID == NULL || strcmp(fmuGUID, AIRSHIP_TOKEN) != 0) {
        log_message(inst, fmi2Error, "logStatusError",
                    supported ? "fmi2Instantiate: the GUID does not match modelDescription.xml"
                              : "fmi2Instantiate: this FMU does not provide that FMI type");
        free(inst);
        return NULL;
    }
    core_reset(&inst->core);
    return inst;
}

FMI2_EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }

FMI2_EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                           fmi2Real tolerance, fmi2Real startTime,
                                           fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    ((Instance*)c)->core.s.time = startTime;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    (void)c;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance* inst = (Instance*)c;
    return result(inst, core_update(&inst->core), "fmi2ExitInitializationMode");
}

FMI2_EXPORT fmi2Status fmi2Terminate(fmi2Component c) {
    (void)c;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    core_reset(&((Instance*)c)->core);
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2Real value[]) {
    Instance* inst = (Instance*)c;
    for (size_t i = 0; i < nvr; i++) {
        int status = core_get(&inst->core, vr[i], &value[i]);
        if (status != CORE_OK) return result(inst, status, "fmi2GetReal");
    }
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[]) {
    Instance* inst = (Instance*)c;
    for (size_t i = 0; i < nvr; i++) {
        int status = core_set(&inst->core, vr[i], value[i]);
        if (status != CORE_OK) return result(inst, status, "fmi2SetReal");
    }
    return fmi2OK;
}

/* The FMU has Real variables only. */
FMI2_EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return nvr ? unsupported(c, "fmi2GetInteger (no Integer variables)") : fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return nvr ? unsupported(c, "fmi2GetBoolean (no Boolean variables)") : fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     fmi2String value[]) {
    (void)vr;
    (void)value;
    return nvr ? unsupported(c, "fmi2GetString (no String variables)") : fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return nvr ? unsupported(c, "fmi2SetInteger (no Integer variables)") : fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return nvr ? unsupported(c, "fmi2SetBoolean (no Boolean variables)") : fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     const fmi2String value[]) {
    (void)vr;
    (void)value;
    return nvr ? unsupported(c, "fmi2SetString (no String variables)") : fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
    Instance* inst = (Instance*)c;
    AirshipValues* saved = core_save(&inst->core, (AirshipValues*)*FMUstate);
    if (saved == NULL) return unsupported(c, "fmi2GetFMUstate (out of memory)");
    *FMUstate = saved;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    if (FMUstate == NULL) return unsupported(c, "fmi2SetFMUstate with no state");
    core_restore(&((Instance*)c)->core, (const AirshipValues*)FMUstate);
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
    (void)c;
    free(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate,
                                                  size_t* size) {
    (void)c;
    (void)FMUstate;
    *size = SERIALIZED_SIZE;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                             fmi2Byte serializedState[], size_t size) {
    int status = core_serialize((const AirshipValues*)FMUstate, (unsigned char*)serializedState,
                                size);
    return result((Instance*)c, status, "fmi2SerializeFMUstate");
}

FMI2_EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                               size_t size, fmi2FMUstate* FMUstate) {
    AirshipValues* s = *FMUstate ? (AirshipValues*)*FMUstate
                                 : (AirshipValues*)malloc(sizeof(AirshipValues));
    if (s == NULL) return unsupported(c, "fmi2DeSerializeFMUstate (out of memory)");
    int status = core_deserialize((const unsigned char*)serializedState, size, s);
    if (status != CORE_OK) {
        if (*FMUstate == NULL) free(s);
        return result((Instance*)c, status, "fmi2DeSerializeFMUstate");
    }
    *FMUstate = s;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                                    const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown,
                                                    const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[],
                                                    fmi2Real dvUnknown[]) {
    Instance* inst = (Instance*)c;
    int status = core_directional(&inst->core, vUnknown_ref, nUnknown, vKnown_ref, nKnown,
                                  dvKnown, dvUnknown);
    return result(inst, status, "fmi2GetDirectionalDerivative");
}

/* ------------------------------------------------------------------ model exchange */
FMI2_EXPORT fmi2Status fmi2EnterEventMode(fmi2Component c) {
    (void)c;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo* info) {
    (void)c;
    info->newDiscreteStatesNeeded = 0;
    info->terminateSimulation = 0;
    info->nominalsOfContinuousStatesChanged = 0;
    info->valuesOfContinuousStatesChanged = 0;
    info->nextEventTimeDefined = 0;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    (void)c;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                                   fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi2Boolean* enterEventMode,
                                                   fmi2Boolean* terminateSimulation) {
    (void)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = 0;
    *terminateSimulation = 0;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    ((Instance*)c)->core.s.time = time;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Instance* inst = (Instance*)c;
    if (nx != NX) return unsupported(c, "fmi2SetContinuousStates with a wrong number of states");
    memcpy(inst->core.s.x, x, sizeof inst->core.s.x);
    inst->core.fresh = 0;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    Instance* inst = (Instance*)c;
    if (nx != NX) return unsupported(c, "fmi2GetDerivatives with a wrong number of states");
    int status = core_update(&inst->core);
    if (status != CORE_OK) return result(inst, status, "fmi2GetDerivatives");
    memcpy(derivatives, inst->core.xdot, sizeof inst->core.xdot);
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[],
                                              size_t ni) {
    (void)eventIndicators;
    return ni ? unsupported(c, "fmi2GetEventIndicators (the model has none)") : fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Instance* inst = (Instance*)c;
    if (nx != NX) return unsupported(c, "fmi2GetContinuousStates with a wrong number of states");
    memcpy(x, inst->core.s.x, sizeof inst->core.s.x);
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[],
                                                         size_t nx) {
    if (nx != NX) return unsupported(c, "fmi2GetNominalsOfContinuousStates: wrong size");
    for (size_t i = 0; i < nx; i++) x_nominal[i] = 1.0;
    return fmi2OK;
}

/* ------------------------------------------------------------------ co-simulation */
FMI2_EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                   size_t nvr, const fmi2Integer order[],
                                                   const fmi2Real value[]) {
    (void)vr;
    (void)order;
    (void)value;
    return nvr ? unsupported(c, "fmi2SetRealInputDerivatives (inputs are held constant)")
               : fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                    size_t nvr, const fmi2Integer order[],
                                                    fmi2Real value[]) {
    (void)vr;
    (void)order;
    (void)value;
    return nvr ? unsupported(c, "fmi2GetRealOutputDerivatives") : fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance* inst = (Instance*)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!(communicationStepSize > 0.0))
        return unsupported(c, "fmi2DoStep with a communication step size <= 0");
    inst->core.s.time = currentCommunicationPoint;
    return result(inst, core_rk4(&inst->core, communicationStepSize), "fmi2DoStep");
}

FMI2_EXPORT fmi2Status fmi2CancelStep(fmi2Component c) {
    return unsupported(c, "fmi2CancelStep (fmi2DoStep never returns fmi2Pending)");
}

FMI2_EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStatus");
}

FMI2_EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s,
                                         fmi2Real* value) {
    if (s != fmi2LastSuccessfulTime) return unsupported(c, "fmi2GetRealStatus of this kind");
    *value = ((Instance*)c)->core.s.time;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s,
                                            fmi2Integer* value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetIntegerStatus");
}

FMI2_EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s,
                                            fmi2Boolean* value) {
    if (s != fmi2Terminated) return unsupported(c, "fmi2GetBooleanStatus of this kind");
    *value = 0; /* a discarded step may be retried with a shorter one */
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s,
                                           fmi2String* value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStringStatus");
}
