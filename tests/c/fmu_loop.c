/*
 * fmu_loop.c: load an FMU binary with dlopen and run its whole life cycle several
 * times, for valgrind memcheck. Two instances live at once; FMU states are taken,
 * serialised, restored and freed; refused calls (NaN input, bad step) are made too.
 *
 *   fmu_loop LIBRARY GUID STEP NSTEPS INPUT_VRS OUTPUT_VRS
 *
 * INPUT_VRS / OUTPUT_VRS are comma-separated value references ("-" for none).
 * Exit status 0 when every call returned the expected status.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_VRS 256

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env; (void)name; (void)status; (void)category; (void)message;
}

static size_t parseVrs(const char *text, fmi2ValueReference *vr) {
    size_t n = 0;
    char *copy, *tok;
    if (strcmp(text, "-") == 0) return 0;
    copy = strdup(text);
    for (tok = strtok(copy, ","); tok && n < MAX_VRS; tok = strtok(NULL, ","))
        vr[n++] = (fmi2ValueReference)strtoul(tok, NULL, 10);
    free(copy);
    return n;
}

#define LOAD(name) fmi2##name##TYPE *name = (fmi2##name##TYPE *)dlsym(lib, "fmi2" #name); \
    if (!name) { fprintf(stderr, "missing fmi2" #name "\n"); return 2; }

#define EXPECT(call, status) do { if ((call) != (status)) { \
    fprintf(stderr, "%s:%d: %s did not return %d\n", __FILE__, __LINE__, #call, status); \
    return 1; } } while (0)

int main(int argc, char **argv) {
    fmi2ValueReference in[MAX_VRS], out[MAX_VRS];
    fmi2Real u[MAX_VRS], y[MAX_VRS];
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    void *lib;
    const char *guid;
    double H;
    long nSteps, k;
    size_t nIn, nOut, i;
    int round;

    if (argc != 7) {
        fprintf(stderr, "usage: %s LIBRARY GUID STEP NSTEPS INPUT_VRS OUTPUT_VRS\n", argv[0]);
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    guid = argv[2];
    H = atof(argv[3]);
    nSteps = atol(argv[4]);
    nIn = parseVrs(argv[5], in);
    nOut = parseVrs(argv[6], out);

    {
        LOAD(Instantiate) LOAD(FreeInstance) LOAD(SetupExperiment)
        LOAD(EnterInitializationMode) LOAD(ExitInitializationMode) LOAD(Terminate)
        LOAD(Reset) LOAD(SetReal) LOAD(GetReal) LOAD(DoStep) LOAD(GetFMUstate)
        LOAD(SetFMUstate) LOAD(FreeFMUstate) LOAD(SerializedFMUstateSize)
        LOAD(SerializeFMUstate) LOAD(DeSerializeFMUstate) LOAD(SetDebugLogging)

        for (round = 0; round < 3; round++) {
            fmi2Component a = Instantiate("a", fmi2CoSimulation, guid, "", &cb, 0, round == 1);
            fmi2Component b = Instantiate("b", fmi2CoSimulation, guid, "", &cb, 0, 0);
            fmi2Component none = Instantiate("c", fmi2CoSimulation, "{wrong}", "", &cb, 0, 0);
            fmi2FMUstate s = NULL, s2 = NULL;
            fmi2Real nan = NAN;
            size_t size = 0;
            char *blob;
            double t = 0.0;

            if (!a || !b || none) { fprintf(stderr, "instantiate\n"); return 1; }
            EXPECT(SetDebugLogging(a, 1, 0, NULL), fmi2OK);
            EXPECT(SetupExperiment(a, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
            EXPECT(SetupExperiment(b, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
            EXPECT(EnterInitializationMode(a), fmi2OK);
            EXPECT(EnterInitializationMode(b), fmi2OK);
            EXPECT(ExitInitializationMode(a), fmi2OK);
            EXPECT(ExitInitializationMode(b), fmi2OK);
            EXPECT(GetReal(a, out, nOut, y), fmi2OK);

            for (k = 0; k < nSteps; k++) {
                for (i = 0; i < nIn; i++) u[i] = 0.1 * sin(0.01 * (double)k + (double)i);
                EXPECT(SetReal(a, in, nIn, u), fmi2OK);
                EXPECT(SetReal(b, in, nIn, u), fmi2OK);
                if (nIn > 0) EXPECT(SetReal(a, in, 1, &nan), fmi2Error);
                EXPECT(DoStep(a, t, H, fmi2True), fmi2OK);
                EXPECT(DoStep(b, t, H, fmi2True), fmi2OK);
                EXPECT(DoStep(a, t, -H, fmi2True), fmi2Error);
                t += H;
                EXPECT(GetReal(a, out, nOut, y), fmi2OK);
                EXPECT(GetReal(b, out, nOut, y), fmi2OK);
                if (k % 10 == 0) {
                    EXPECT(GetFMUstate(a, &s), fmi2OK);  /* reused after the first */
                    EXPECT(SerializedFMUstateSize(a, s, &size), fmi2OK);
                    blob = (char *)malloc(size);
                    EXPECT(SerializeFMUstate(a, s, blob, size), fmi2OK);
                    EXPECT(DeSerializeFMUstate(b, blob, size, &s2), fmi2OK);
                    EXPECT(DeSerializeFMUstate(b, blob, size / 2, &s2), fmi2Error);
                    free(blob);
                    EXPECT(SetFMUstate(b, s2), fmi2OK);
                    EXPECT(FreeFMUstate(b, &s2), fmi2OK);
                }
            }
            EXPECT(SetFMUstate(a, s), fmi2OK);
            EXPECT(FreeFMUstate(a, &s), fmi2OK);
            EXPECT(Terminate(a), fmi2OK);
            EXPECT(Reset(b), fmi2OK);
            FreeInstance(a);
            FreeInstance(b);
        }
    }
    dlclose(lib);
    return 0;
}
