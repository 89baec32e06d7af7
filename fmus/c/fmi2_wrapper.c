/*
 * fmi2_wrapper.c: the one hand-written FMI 2.0 Co-Simulation wrapper shared by every
 * sotm-cosim FMU, in the style of the Reference FMUs' fmi2Functions.c.
 *
 * The model is a discrete-time block given as three CasADi-generated C functions
 *   init(t, u, p) -> x0,   step(t, x, u, p, h) -> x_next,   output(t, x, u, p) -> y
 * plus the generated description in "model.h" (MODEL_INFO). See models/block.py for
 * the semantics this file reproduces, sub-stepping included.
 *
 * Rules kept throughout:
 *  - no global mutable state: everything lives in the Instance (CasADi work arrays too);
 *  - every call checks the state machine and its arguments first and returns early
 *    with a logged message;
 *  - a refused call changes nothing, so the instance stays usable; a failed
 *    computation (non-finite state) puts the instance into the Error state, from
 *    which fmi2SetFMUstate, fmi2Reset or fmi2FreeInstance lead on;
 *  - error messages are always passed to the logger (they explain an fmi2Error);
 *    the "logCalls" trace only when debug logging is on.
 */

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

/* ------------------------------------------------------------------------------------
 * Instance
 * ---------------------------------------------------------------------------------- */

typedef enum {
    Instantiated       = 1 << 0,
    InitializationMode = 1 << 1,
    StepComplete       = 1 << 2,
    Terminated         = 1 << 3,
    Error              = 1 << 4
} ModelState;

#define ANY_STATE (Instantiated | InitializationMode | StepComplete | Terminated | Error)

/* Log categories, in the order of the modelDescription's LogCategories. */
typedef enum { LOG_ERROR = 0, LOG_WARNING, LOG_CALLS, N_LOG_CATEGORIES } LogCategory;
static const char *const LOG_CATEGORY_NAMES[N_LOG_CATEGORIES] = {
    "logStatusError", "logStatusWarning", "logCalls"
};

enum { F_INIT = 0, F_STEP, F_OUTPUT, N_FUNCTIONS };

typedef struct {
    const ModelInfo *model;
    char *instanceName;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    int logOn[N_LOG_CATEGORIES];

    /* the part that an FMU state captures (see serialisation below) */
    ModelState state;
    int dirty;          /* y (and x0 in initialization mode) must be recomputed */
    double time;
    double *values;     /* one block: x | u | p | y */
    double *x, *u, *p, *y;

    /* scratch */
    double *xA, *xB;    /* sub-step ping-pong buffers */
    const casadi_real **arg;
    casadi_real **res;
    casadi_int *iw;
    casadi_real *w;
    int mem[N_FUNCTIONS];
} Instance;

static size_t nValues(const ModelInfo *m) {
    return (size_t)(m->nx + m->nu + m->np + m->ny);
}

static const CasadiFunction *modelFunction(const ModelInfo *m, int i) {
    return i == F_INIT ? &m->init : i == F_STEP ? &m->step : &m->output;
}

/* ------------------------------------------------------------------------------------
 * Logging
 * ---------------------------------------------------------------------------------- */

/* Format, escape '%' (the FMI logger takes a printf format) and pass on. */
static void emitMessage(fmi2CallbackLogger logger, fmi2ComponentEnvironment environment,
                        fmi2String instanceName, fmi2Status status, LogCategory category,
                        const char *format, va_list args) {
    char message[1024], escaped[2048];
    size_t i, j;

    vsnprintf(message, sizeof(message), format, args);
    for (i = 0, j = 0; message[i] && j + 2 < sizeof(escaped); i++) {
        if (message[i] == '%') escaped[j++] = '%';
        escaped[j++] = message[i];
    }
    escaped[j] = '\0';
    logger(environment, instanceName, status, LOG_CATEGORY_NAMES[category], escaped);
}

static void logMessage(const Instance *c, fmi2Status status, LogCategory category,
                       const char *format, ...) {
    va_list args;
    if (!c->logger || !c->logOn[category]) return;
    va_start(args, format);
    emitMessage(c->logger, c->environment, c->instanceName, status, category, format, args);
    va_end(args);
}

/* For fmi2Instantiate's refusals, before an instance exists. */
static void logNoInstance(const fmi2CallbackFunctions *functions, fmi2String instanceName,
                          const char *format, ...) {
    va_list args;
    if (!functions->logger) return;
    va_start(args, format);
    emitMessage(functions->logger, functions->componentEnvironment,
                instanceName ? instanceName : "", fmi2Error, LOG_ERROR, format, args);
    va_end(args);
}

#define LOG_ERROR_(c, ...) logMessage((c), fmi2Error, LOG_ERROR, __VA_ARGS__)
#define LOG_CALL_(c, ...)  logMessage((c), fmi2OK, LOG_CALLS, __VA_ARGS__)

/* ------------------------------------------------------------------------------------
 * State machine (masks as in the FMI 2.0 CS state diagram)
 * ---------------------------------------------------------------------------------- */

#define MASK_fmi2SetDebugLogging          ANY_STATE
#define MASK_fmi2SetupExperiment          Instantiated
#define MASK_fmi2EnterInitializationMode  Instantiated
#define MASK_fmi2ExitInitializationMode   InitializationMode
#define MASK_fmi2Terminate                StepComplete
#define MASK_fmi2Reset                    ANY_STATE
#define MASK_fmi2GetReal                  (InitializationMode | StepComplete | Terminated | Error)
#define MASK_fmi2GetInteger               MASK_fmi2GetReal
#define MASK_fmi2GetBoolean               MASK_fmi2GetReal
#define MASK_fmi2GetString                MASK_fmi2GetReal
#define MASK_fmi2SetReal                  (Instantiated | InitializationMode | StepComplete)
#define MASK_fmi2SetInteger               MASK_fmi2SetReal
#define MASK_fmi2SetBoolean               MASK_fmi2SetReal
#define MASK_fmi2SetString                MASK_fmi2SetReal
#define MASK_fmi2GetFMUstate              ANY_STATE
#define MASK_fmi2SetFMUstate              ANY_STATE
#define MASK_fmi2FreeFMUstate             ANY_STATE
#define MASK_fmi2SerializedFMUstateSize   ANY_STATE
#define MASK_fmi2SerializeFMUstate        ANY_STATE
#define MASK_fmi2DeSerializeFMUstate      ANY_STATE
#define MASK_fmi2GetDirectionalDerivative (InitializationMode | StepComplete | Terminated | Error)
#define MASK_fmi2SetRealInputDerivatives  (Instantiated | InitializationMode | StepComplete)
#define MASK_fmi2GetRealOutputDerivatives (StepComplete | Terminated | Error)
#define MASK_fmi2DoStep                   StepComplete
#define MASK_fmi2CancelStep               StepComplete
#define MASK_fmi2GetStatus                (StepComplete | Terminated)
#define MASK_fmi2GetRealStatus            MASK_fmi2GetStatus
#define MASK_fmi2GetIntegerStatus         MASK_fmi2GetStatus
#define MASK_fmi2GetBooleanStatus         MASK_fmi2GetStatus
#define MASK_fmi2GetStringStatus          MASK_fmi2GetStatus

static const char *stateName(ModelState s) {
    switch (s) {
    case Instantiated:       return "Instantiated";
    case InitializationMode: return "InitializationMode";
    case StepComplete:       return "StepComplete";
    case Terminated:         return "Terminated";
    default:                 return "Error";
    }
}

static int allowedState(Instance *c, int mask, const char *function) {
    if (!c) return 0;
    if (!(c->state & mask)) {
        LOG_ERROR_(c, "%s: illegal call sequence: not allowed in state %s.",
                   function, stateName(c->state));
        return 0;
    }
    LOG_CALL_(c, "%s", function);
    return 1;
}

#define S ((Instance *)c)
#define ASSERT_STATE(F) if (!allowedState(S, MASK_##F, #F)) return fmi2Error;

static int nullPointer(Instance *c, const char *function, const char *arg, const void *p) {
    if (p) return 0;
    LOG_ERROR_(c, "%s: invalid argument %s = NULL.", function, arg);
    return 1;
}

/* ------------------------------------------------------------------------------------
 * Model evaluation
 * ---------------------------------------------------------------------------------- */

static int callInit(Instance *c, double t, double *x0) {
    c->arg[0] = &t; c->arg[1] = c->u; c->arg[2] = c->p;
    c->res[0] = x0;
    return c->model->init.eval(c->arg, c->res, c->iw, c->w, c->mem[F_INIT]);
}

static int callStep(Instance *c, double t, const double *x, double h, double *xNext) {
    c->arg[0] = &t; c->arg[1] = x; c->arg[2] = c->u; c->arg[3] = c->p; c->arg[4] = &h;
    c->res[0] = xNext;
    return c->model->step.eval(c->arg, c->res, c->iw, c->w, c->mem[F_STEP]);
}

static int callOutput(Instance *c) {
    c->arg[0] = &c->time; c->arg[1] = c->x; c->arg[2] = c->u; c->arg[3] = c->p;
    c->res[0] = c->y;
    return c->model->output.eval(c->arg, c->res, c->iw, c->w, c->mem[F_OUTPUT]);
}

/* Bring x (in initialization mode) and y up to date with time, u and p. */
static fmi2Status updateValues(Instance *c, const char *function) {
    if (!c->dirty) return fmi2OK;
    if (c->state & (Instantiated | InitializationMode)) {
        if (callInit(c, c->time, c->x) != 0) {
            LOG_ERROR_(c, "%s: the model's init function failed.", function);
            return fmi2Error;
        }
    }
    if (callOutput(c) != 0) {
        LOG_ERROR_(c, "%s: the model's output function failed.", function);
        return fmi2Error;
    }
    c->dirty = 0;
    return fmi2OK;
}

static void setStartValues(Instance *c) {
    const ModelInfo *m = c->model;
    size_t i;
    memset(c->values, 0, nValues(m) * sizeof(double));
    for (i = 0; i < m->nVariables; i++) {
        const VariableInfo *v = &m->variables[i];
        if (v->kind == KIND_PARAMETER) c->p[v->index] = v->start;
        else if (v->kind == KIND_INPUT) c->u[v->index] = v->start;
    }
    c->time = 0.0;
    c->dirty = 1;
}

/* ------------------------------------------------------------------------------------
 * Creation and destruction
 * ---------------------------------------------------------------------------------- */

static void freeInstance(Instance *c) {
    int i;
    if (!c) return;
    for (i = 0; i < N_FUNCTIONS; i++) {
        const CasadiFunction *f = modelFunction(c->model, i);
        if (c->mem[i] >= 0) f->release(c->mem[i]);
        f->decref();
    }
    free(c->values); free(c->xA); free(c->xB);
    free((void *)c->arg); free(c->res); free(c->iw); free(c->w);
    free(c->instanceName);
    free(c);
}

static Instance *createInstance(const ModelInfo *m, fmi2String instanceName,
                                const fmi2CallbackFunctions *functions, fmi2Boolean loggingOn) {
    casadi_int szArg = 1, szRes = 1, szIw = 1, szW = 1;
    Instance *c = (Instance *)calloc(1, sizeof(Instance));
    size_t nv = nValues(m), nx = (size_t)(m->nx > 0 ? m->nx : 1);
    int i;

    if (!c) return NULL;
    c->model = m;
    c->logger = functions->logger;
    c->environment = functions->componentEnvironment;
    c->logOn[LOG_ERROR] = 1;
    c->logOn[LOG_WARNING] = 1;
    c->logOn[LOG_CALLS] = loggingOn ? 1 : 0;
    c->state = Instantiated;
    for (i = 0; i < N_FUNCTIONS; i++) c->mem[i] = -1;

    c->instanceName = (char *)malloc(strlen(instanceName) + 1);
    if (c->instanceName) strcpy(c->instanceName, instanceName);

    /* the work arrays are sized for the largest of the three functions */
    for (i = 0; i < N_FUNCTIONS; i++) {
        const CasadiFunction *f = modelFunction(m, i);
        casadi_int a = 0, r = 0, iw = 0, w = 0;
        f->incref();
        c->mem[i] = f->checkout();
        f->work(&a, &r, &iw, &w);
        if (a > szArg) szArg = a;
        if (r > szRes) szRes = r;
        if (iw > szIw) szIw = iw;
        if (w > szW) szW = w;
    }

    c->values = (double *)calloc(nv > 0 ? nv : 1, sizeof(double));
    c->xA = (double *)calloc(nx, sizeof(double));
    c->xB = (double *)calloc(nx, sizeof(double));
    c->arg = (const casadi_real **)calloc((size_t)szArg, sizeof(casadi_real *));
    c->res = (casadi_real **)calloc((size_t)szRes, sizeof(casadi_real *));
    c->iw = (casadi_int *)calloc((size_t)szIw, sizeof(casadi_int));
    c->w = (casadi_real *)calloc((size_t)szW, sizeof(casadi_real));

    if (!c->instanceName || !c->values || !c->xA || !c->xB || !c->arg || !c->res
        || !c->iw || !c->w) {
        freeInstance(c);
        return NULL;
    }
    for (i = 0; i < N_FUNCTIONS; i++) {
        if (c->mem[i] < 0) { freeInstance(c); return NULL; }
    }

    c->x = c->values;
    c->u = c->x + m->nx;
    c->p = c->u + m->nu;
    c->y = c->p + m->np;
    setStartValues(c);
    return c;
}

/* ------------------------------------------------------------------------------------
 * Inquire version numbers and set debug logging
 * ---------------------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    size_t i;
    int k;
    ASSERT_STATE(fmi2SetDebugLogging)

    if (nCategories > 0 && nullPointer(S, "fmi2SetDebugLogging", "categories[]", categories))
        return fmi2Error;

    for (i = 0; i < nCategories; i++) {
        int found = 0;
        for (k = 0; k < N_LOG_CATEGORIES; k++) {
            if (categories[i] && strcmp(categories[i], LOG_CATEGORY_NAMES[k]) == 0) found = 1;
        }
        if (!found) {
            LOG_ERROR_(S, "fmi2SetDebugLogging: unknown log category \"%s\".",
                       categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
    }

    for (k = 0; k < N_LOG_CATEGORIES; k++) {
        int listed = nCategories == 0;
        for (i = 0; i < nCategories; i++) {
            if (strcmp(categories[i], LOG_CATEGORY_NAMES[k]) == 0) listed = 1;
        }
        /* errors stay on: they are the only explanation an fmi2Error gets */
        if (listed && k != LOG_ERROR) S->logOn[k] = loggingOn ? 1 : 0;
    }
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------
 * Creation and destruction of FMU instances and setting debug status
 * ---------------------------------------------------------------------------------- */

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    const ModelInfo *m = &MODEL_INFO;
    Instance *c;

    (void)fmuResourceLocation;  /* the model needs no resources */
    (void)visible;

    if (!functions) return NULL;  /* nowhere to report to */
    if (!instanceName || instanceName[0] == '\0') {
        logNoInstance(functions, instanceName, "fmi2Instantiate: missing instance name.");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        logNoInstance(functions, instanceName,
                      "fmi2Instantiate: this FMU supports Co-Simulation only.");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, m->guid) != 0) {
        logNoInstance(functions, instanceName, "fmi2Instantiate: wrong GUID %s, expected %s.",
                      fmuGUID ? fmuGUID : "(null)", m->guid);
        return NULL;
    }

    c = createInstance(m, instanceName, functions, loggingOn);
    if (!c) {
        logNoInstance(functions, instanceName, "fmi2Instantiate: out of memory.");
        return NULL;
    }
    LOG_CALL_(c, "fmi2Instantiate: %s", m->modelIdentifier);
    return c;
}

void fmi2FreeInstance(fmi2Component c) {
    if (!c) return;
    LOG_CALL_(S, "fmi2FreeInstance");
    freeInstance(S);
}

/* ------------------------------------------------------------------------------------
 * Enter and exit initialization mode, terminate and reset
 * ---------------------------------------------------------------------------------- */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime) {
    (void)toleranceDefined; (void)tolerance;  /* fixed-step model: nothing to tune */
    (void)stopTimeDefined; (void)stopTime;
    ASSERT_STATE(fmi2SetupExperiment)

    if (!isfinite(startTime)) {
        LOG_ERROR_(S, "fmi2SetupExperiment: startTime = %g is not finite.", startTime);
        return fmi2Error;
    }
    S->time = startTime;
    S->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ASSERT_STATE(fmi2EnterInitializationMode)
    S->state = InitializationMode;
    S->dirty = 1;
    return fmi2OK;
}

/* Every parameter against its [min, max]: all violations are logged, then refused. */
static int parametersInRange(Instance *c, const char *function) {
    const ModelInfo *m = c->model;
    size_t i;
    int ok = 1;
    for (i = 0; i < m->nVariables; i++) {
        const VariableInfo *v = &m->variables[i];
        double value;
        if (v->kind != KIND_PARAMETER) continue;
        value = c->p[v->index];
        if (!(value >= v->min && value <= v->max)) {
            LOG_ERROR_(c, "%s: parameter \"%s\" = %.15g is outside its range [%.15g, %.15g].",
                       function, v->name, value, v->min, v->max);
            ok = 0;
        }
    }
    return ok;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ASSERT_STATE(fmi2ExitInitializationMode)

    if (!parametersInRange(S, "fmi2ExitInitializationMode")) return fmi2Error;

    /* x0 = init(t0, u, p) and y = output(t0, x0, u, p): outputs valid from here on */
    S->dirty = 1;
    if (updateValues(S, "fmi2ExitInitializationMode") != fmi2OK) {
        S->state = Error;
        return fmi2Error;
    }
    S->state = StepComplete;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ASSERT_STATE(fmi2Terminate)
    S->state = Terminated;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    ASSERT_STATE(fmi2Reset)
    S->state = Instantiated;
    setStartValues(S);
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------
 * Getting and setting variable values
 * ---------------------------------------------------------------------------------- */

static const VariableInfo *lookup(Instance *c, const char *function, fmi2ValueReference vr,
                                  int wantInteger) {
    const VariableInfo *v;
    if (vr >= c->model->nVariables) {
        LOG_ERROR_(c, "%s: unknown value reference %u.", function, (unsigned)vr);
        return NULL;
    }
    v = &c->model->variables[vr];
    if (v->isInteger != wantInteger) {
        LOG_ERROR_(c, "%s: variable \"%s\" (vr %u) is of type %s.", function, v->name,
                   (unsigned)vr, v->isInteger ? "Integer" : "Real");
        return NULL;
    }
    return v;
}

static double *valuePointer(Instance *c, const VariableInfo *v) {
    switch (v->kind) {
    case KIND_TIME:      return &c->time;
    case KIND_PARAMETER: return &c->p[v->index];
    case KIND_INPUT:     return &c->u[v->index];
    case KIND_OUTPUT:    return &c->y[v->index];
    default:             return &c->x[v->index];
    }
}

static fmi2Status getValues(Instance *c, const char *function, const fmi2ValueReference vr[],
                            size_t nvr, fmi2Real realValue[], fmi2Integer intValue[]) {
    size_t i;
    const int wantInteger = intValue != NULL;

    if (nvr == 0) return fmi2OK;
    if (nullPointer(c, function, "vr[]", vr)) return fmi2Error;
    if (nullPointer(c, function, "value[]", wantInteger ? (const void *)intValue
                                                         : (const void *)realValue))
        return fmi2Error;

    for (i = 0; i < nvr; i++) {
        if (!lookup(c, function, vr[i], wantInteger)) return fmi2Error;
    }
    if (c->state != Error && updateValues(c, function) != fmi2OK) {
        c->state = Error;
        return fmi2Error;
    }
    for (i = 0; i < nvr; i++) {
        double value = *valuePointer(c, &c->model->variables[vr[i]]);
        if (wantInteger) intValue[i] = (fmi2Integer)value;
        else realValue[i] = value;
    }
    return fmi2OK;
}

/* All values are checked before any is set, so a refused call changes nothing. */
static fmi2Status setValues(Instance *c, const char *function, const fmi2ValueReference vr[],
                            size_t nvr, const fmi2Real realValue[],
                            const fmi2Integer intValue[]) {
    size_t i;
    const int wantInteger = intValue != NULL;

    if (nvr == 0) return fmi2OK;
    if (nullPointer(c, function, "vr[]", vr)) return fmi2Error;
    if (nullPointer(c, function, "value[]", wantInteger ? (const void *)intValue
                                                         : (const void *)realValue))
        return fmi2Error;

    for (i = 0; i < nvr; i++) {
        const VariableInfo *v = lookup(c, function, vr[i], wantInteger);
        double value;
        if (!v) return fmi2Error;
        value = wantInteger ? (double)intValue[i] : realValue[i];
        if (v->kind != KIND_PARAMETER && v->kind != KIND_INPUT) {
            LOG_ERROR_(c, "%s: variable \"%s\" (vr %u) is not an input or parameter and "
                       "cannot be set.", function, v->name, (unsigned)vr[i]);
            return fmi2Error;
        }
        if (v->kind == KIND_PARAMETER && !(c->state & (Instantiated | InitializationMode))) {
            LOG_ERROR_(c, "%s: parameter \"%s\" (vr %u) is fixed and can only be set before "
                       "fmi2ExitInitializationMode.", function, v->name, (unsigned)vr[i]);
            return fmi2Error;
        }
        if (!isfinite(value)) {
            LOG_ERROR_(c, "%s: variable \"%s\" (vr %u): value %g is not finite; refused.",
                       function, v->name, (unsigned)vr[i], value);
            return fmi2Error;
        }
    }

    for (i = 0; i < nvr; i++) {
        const VariableInfo *v = &c->model->variables[vr[i]];
        double value = wantInteger ? (double)intValue[i] : realValue[i];
        *valuePointer(c, v) = value;
        /* outputs follow inputs only through direct feedthrough; x0 may read anything */
        if (v->kind == KIND_PARAMETER || v->feedthrough || c->state != StepComplete)
            c->dirty = 1;
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    ASSERT_STATE(fmi2GetReal)
    return getValues(S, "fmi2GetReal", vr, nvr, value, NULL);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    ASSERT_STATE(fmi2GetInteger)
    return getValues(S, "fmi2GetInteger", vr, nvr, NULL, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    (void)vr; (void)value;
    ASSERT_STATE(fmi2GetBoolean)
    if (nvr == 0) return fmi2OK;
    LOG_ERROR_(S, "fmi2GetBoolean: the model has no Boolean variables.");
    return fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    (void)vr; (void)value;
    ASSERT_STATE(fmi2GetString)
    if (nvr == 0) return fmi2OK;
    LOG_ERROR_(S, "fmi2GetString: the model has no String variables.");
    return fmi2Error;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    ASSERT_STATE(fmi2SetReal)
    return setValues(S, "fmi2SetReal", vr, nvr, value, NULL);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    ASSERT_STATE(fmi2SetInteger)
    return setValues(S, "fmi2SetInteger", vr, nvr, NULL, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    (void)vr; (void)value;
    ASSERT_STATE(fmi2SetBoolean)
    if (nvr == 0) return fmi2OK;
    LOG_ERROR_(S, "fmi2SetBoolean: the model has no Boolean variables.");
    return fmi2Error;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)vr; (void)value;
    ASSERT_STATE(fmi2SetString)
    if (nvr == 0) return fmi2OK;
    LOG_ERROR_(S, "fmi2SetString: the model has no String variables.");
    return fmi2Error;
}

/* ------------------------------------------------------------------------------------
 * FMU state: one flat byte layout serves both the in-memory fmi2FMUstate and its
 * serialisation, so a round trip is a memcpy and bit-exact.
 *   StateHeader | x | u | p | y   (doubles)
 * ---------------------------------------------------------------------------------- */

#define STATE_MAGIC   0x534f544dU  /* "SOTM" */
#define STATE_VERSION 1U

typedef struct {
    uint32_t magic;
    uint32_t version;
    uint64_t size;      /* total bytes, header included */
    uint64_t guidHash;  /* refuses a state of another model */
    int32_t nx, nu, np, ny;
    int32_t state;
    int32_t dirty;
    double time;
} StateHeader;

static uint64_t fnv1a(const char *s) {
    uint64_t h = 1469598103934665603ULL;
    for (; *s; s++) { h ^= (unsigned char)*s; h *= 1099511628211ULL; }
    return h;
}

static size_t stateSize(const ModelInfo *m) {
    return sizeof(StateHeader) + nValues(m) * sizeof(double);
}

static void writeState(const Instance *c, unsigned char *buffer) {
    const ModelInfo *m = c->model;
    StateHeader h;
    memset(&h, 0, sizeof(h));
    h.magic = STATE_MAGIC;
    h.version = STATE_VERSION;
    h.size = stateSize(m);
    h.guidHash = fnv1a(m->guid);
    h.nx = m->nx; h.nu = m->nu; h.np = m->np; h.ny = m->ny;
    h.state = (int32_t)c->state;
    h.dirty = c->dirty;
    h.time = c->time;
    memcpy(buffer, &h, sizeof(h));
    memcpy(buffer + sizeof(h), c->values, nValues(m) * sizeof(double));
}

/* The header of a state blob, or NULL (logged) when it does not belong to this model. */
static int checkState(Instance *c, const char *function, const unsigned char *buffer,
                      size_t size) {
    const ModelInfo *m = c->model;
    StateHeader h;
    if (size < sizeof(StateHeader)) {
        LOG_ERROR_(c, "%s: FMU state of %lu bytes is too short.", function, (unsigned long)size);
        return 0;
    }
    memcpy(&h, buffer, sizeof(h));
    if (h.magic != STATE_MAGIC || h.version != STATE_VERSION) {
        LOG_ERROR_(c, "%s: not an FMU state of this wrapper (bad magic or version).", function);
        return 0;
    }
    if (h.guidHash != fnv1a(m->guid) || h.nx != m->nx || h.nu != m->nu || h.np != m->np
        || h.ny != m->ny) {
        LOG_ERROR_(c, "%s: the FMU state belongs to another model.", function);
        return 0;
    }
    if (h.size != stateSize(m) || size < h.size) {
        LOG_ERROR_(c, "%s: FMU state has %lu bytes, expected %lu.", function,
                   (unsigned long)size, (unsigned long)stateSize(m));
        return 0;
    }
    if (!(h.state & ANY_STATE)) {
        LOG_ERROR_(c, "%s: FMU state holds an invalid model state %d.", function, (int)h.state);
        return 0;
    }
    return 1;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    unsigned char *buffer;
    ASSERT_STATE(fmi2GetFMUstate)
    if (nullPointer(S, "fmi2GetFMUstate", "FMUstate", FMUstate)) return fmi2Error;

    buffer = (unsigned char *)*FMUstate;  /* a non-NULL state is ours: reuse it */
    if (buffer && !checkState(S, "fmi2GetFMUstate", buffer, stateSize(S->model)))
        return fmi2Error;
    if (!buffer) buffer = (unsigned char *)malloc(stateSize(S->model));
    if (!buffer) {
        LOG_ERROR_(S, "fmi2GetFMUstate: out of memory.");
        return fmi2Error;
    }
    writeState(S, buffer);
    *FMUstate = buffer;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    const unsigned char *buffer = (const unsigned char *)FMUstate;
    StateHeader h;
    ASSERT_STATE(fmi2SetFMUstate)
    if (nullPointer(S, "fmi2SetFMUstate", "FMUstate", FMUstate)) return fmi2Error;
    if (!checkState(S, "fmi2SetFMUstate", buffer, stateSize(S->model))) return fmi2Error;

    memcpy(&h, buffer, sizeof(h));
    S->state = (ModelState)h.state;
    S->dirty = h.dirty;
    S->time = h.time;
    memcpy(S->values, buffer + sizeof(h), nValues(S->model) * sizeof(double));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ASSERT_STATE(fmi2FreeFMUstate)
    if (!FMUstate) return fmi2OK;
    free(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    ASSERT_STATE(fmi2SerializedFMUstateSize)
    if (nullPointer(S, "fmi2SerializedFMUstateSize", "size", size)) return fmi2Error;
    (void)FMUstate;  /* every state of a model has the same size */
    *size = stateSize(S->model);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size) {
    ASSERT_STATE(fmi2SerializeFMUstate)
    if (nullPointer(S, "fmi2SerializeFMUstate", "FMUstate", FMUstate)) return fmi2Error;
    if (nullPointer(S, "fmi2SerializeFMUstate", "serializedState", serializedState))
        return fmi2Error;
    if (size < stateSize(S->model)) {
        LOG_ERROR_(S, "fmi2SerializeFMUstate: buffer of %lu bytes, need %lu.",
                   (unsigned long)size, (unsigned long)stateSize(S->model));
        return fmi2Error;
    }
    if (!checkState(S, "fmi2SerializeFMUstate", (const unsigned char *)FMUstate,
                    stateSize(S->model)))
        return fmi2Error;
    memcpy(serializedState, FMUstate, stateSize(S->model));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    unsigned char *buffer;
    ASSERT_STATE(fmi2DeSerializeFMUstate)
    if (nullPointer(S, "fmi2DeSerializeFMUstate", "serializedState", serializedState))
        return fmi2Error;
    if (nullPointer(S, "fmi2DeSerializeFMUstate", "FMUstate", FMUstate)) return fmi2Error;
    if (!checkState(S, "fmi2DeSerializeFMUstate", (const unsigned char *)serializedState, size))
        return fmi2Error;

    buffer = (unsigned char *)*FMUstate;
    if (!buffer) buffer = (unsigned char *)malloc(stateSize(S->model));
    if (!buffer) {
        LOG_ERROR_(S, "fmi2DeSerializeFMUstate: out of memory.");
        return fmi2Error;
    }
    memcpy(buffer, serializedState, stateSize(S->model));
    *FMUstate = buffer;
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------
 * Partial derivatives: not provided (providesDirectionalDerivative="false")
 * ---------------------------------------------------------------------------------- */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown;
    (void)dvKnown; (void)dvUnknown;
    ASSERT_STATE(fmi2GetDirectionalDerivative)
    LOG_ERROR_(S, "fmi2GetDirectionalDerivative: not provided by this FMU.");
    return fmi2Error;
}

/* ------------------------------------------------------------------------------------
 * Co-Simulation
 * ---------------------------------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    ASSERT_STATE(fmi2SetRealInputDerivatives)
    if (nvr == 0) return fmi2OK;
    LOG_ERROR_(S, "fmi2SetRealInputDerivatives: inputs are held constant over a step "
               "(canInterpolateInputs=\"false\").");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    ASSERT_STATE(fmi2GetRealOutputDerivatives)
    if (nvr == 0) return fmi2OK;
    LOG_ERROR_(S, "fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder=\"0\").");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    const ModelInfo *m;
    double H = communicationStepSize, t = currentCommunicationPoint, h, n;
    double *x, *xNext;
    long i, nSteps;

    (void)noSetFMUStatePriorToCurrentPoint;
    ASSERT_STATE(fmi2DoStep)
    m = S->model;

    if (!(H > 0.0) || !isfinite(H)) {
        LOG_ERROR_(S, "fmi2DoStep: communicationStepSize = %g must be positive and finite.", H);
        return fmi2Error;
    }
    if (!isfinite(t) || fabs(t - S->time) > TIME_TOLERANCE * fmax(1.0, fabs(S->time))) {
        LOG_ERROR_(S, "fmi2DoStep: currentCommunicationPoint = %.17g differs from the "
                   "FMU time %.17g.", t, S->time);
        return fmi2Error;
    }

    /* the very rule of models.block.substeps */
    n = ceil(H / m->maxStep - SUBSTEP_TOLERANCE);
    if (n < 1.0) n = 1.0;
    if (n > 1e12) {
        LOG_ERROR_(S, "fmi2DoStep: communicationStepSize = %g needs %g sub-steps.", H, n);
        return fmi2Error;
    }
    nSteps = (long)n;
    h = H / n;

    /* step into scratch buffers: the instance changes only on success */
    x = S->x;
    xNext = S->xA;
    for (i = 0; i < nSteps; i++) {
        if (callStep(S, t + (double)i * h, x, h, xNext) != 0) {
            LOG_ERROR_(S, "fmi2DoStep: the model's step function failed at t = %.17g.",
                       t + (double)i * h);
            S->state = Error;
            return fmi2Error;
        }
        x = xNext;
        xNext = (x == S->xA) ? S->xB : S->xA;
    }
    for (i = 0; i < m->nx; i++) {
        if (!isfinite(x[i])) {
            LOG_ERROR_(S, "fmi2DoStep: state \"%s\" became %g at t = %.17g; the model "
                       "diverged.", m->variables[1 + m->np + m->nu + m->ny + i].name,
                       x[i], t + H);
            S->state = Error;
            return fmi2Error;
        }
    }

    if (nSteps > 0 && m->nx > 0) memcpy(S->x, x, (size_t)m->nx * sizeof(double));
    S->time = t + H;
    S->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    ASSERT_STATE(fmi2CancelStep)
    LOG_ERROR_(S, "fmi2CancelStep: fmi2DoStep never runs asynchronously.");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    ASSERT_STATE(fmi2GetStatus)
    LOG_ERROR_(S, "fmi2GetStatus: no status of this kind (fmi2DoStep never returns fmi2Pending).");
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    ASSERT_STATE(fmi2GetRealStatus)
    if (nullPointer(S, "fmi2GetRealStatus", "value", value)) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = S->time;
        return fmi2OK;
    }
    LOG_ERROR_(S, "fmi2GetRealStatus: no Real status of kind %d.", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)value;
    ASSERT_STATE(fmi2GetIntegerStatus)
    LOG_ERROR_(S, "fmi2GetIntegerStatus: no Integer status of kind %d.", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    ASSERT_STATE(fmi2GetBooleanStatus)
    if (nullPointer(S, "fmi2GetBooleanStatus", "value", value)) return fmi2Error;
    if (s == fmi2Terminated) {
        *value = fmi2False;  /* the model never asks to stop */
        return fmi2OK;
    }
    LOG_ERROR_(S, "fmi2GetBooleanStatus: no Boolean status of kind %d.", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)value;
    ASSERT_STATE(fmi2GetStringStatus)
    LOG_ERROR_(S, "fmi2GetStringStatus: no String status of kind %d.", (int)s);
    return fmi2Discard;
}

/* ------------------------------------------------------------------------------------
 * Model Exchange: not supported. The stubs exist for tools that resolve every
 * fmi2 symbol; each returns fmi2Error.
 * ---------------------------------------------------------------------------------- */

static fmi2Status notModelExchange(fmi2Component c, const char *function) {
    if (c) LOG_ERROR_(S, "%s: this FMU supports Co-Simulation only.", function);
    return fmi2Error;
}

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    return notModelExchange(c, "fmi2EnterEventMode");
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    (void)eventInfo;
    return notModelExchange(c, "fmi2NewDiscreteStates");
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    return notModelExchange(c, "fmi2EnterContinuousTimeMode");
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return notModelExchange(c, "fmi2CompletedIntegratorStep");
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    (void)time;
    return notModelExchange(c, "fmi2SetTime");
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    return notModelExchange(c, "fmi2SetContinuousStates");
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    (void)derivatives; (void)nx;
    return notModelExchange(c, "fmi2GetDerivatives");
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators; (void)ni;
    return notModelExchange(c, "fmi2GetEventIndicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    return notModelExchange(c, "fmi2GetContinuousStates");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    (void)x_nominal; (void)nx;
    return notModelExchange(c, "fmi2GetNominalsOfContinuousStates");
}
