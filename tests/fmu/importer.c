/* A second, independent FMI 2.0 importer for MaizeLab.fmu (the first is fmpy).
 *
 * Declares the FMI 2.0 types itself (as in fmi2TypesPlatform.h / fmi2FunctionTypes.h),
 * dlopens binaries/linux64/MaizeLab.so from an unzipped .fmu, resolves every one of the 44
 * fmi2 functions, then instantiates, initialises, steps, reads outputs, takes and restores an
 * FMU state, checks that a wrong GUID gives NULL, and frees.
 *
 * usage: importer SO_PATH GUID SCENARIO N_STEPS STEP_SIZE
 * prints "probe_1 <k> <value>" after each step (%.17g), then "state_roundtrip ok" and
 * "done"; exit status 0 on success.
 *
 * build: cc -O1 -o importer importer.c -ldl
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*Instantiate_t)(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                       fmi2Boolean, fmi2Boolean);
typedef void (*FreeInstance_t)(fmi2Component);
typedef fmi2Status (*SetupExperiment_t)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
typedef fmi2Status (*Component_t)(fmi2Component);
typedef fmi2Status (*GetReal_t)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
typedef fmi2Status (*GetInteger_t)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Integer[]);
typedef fmi2Status (*GetString_t)(fmi2Component, const fmi2ValueReference[], size_t, fmi2String[]);
typedef fmi2Status (*SetString_t)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2String[]);
typedef fmi2Status (*DoStep_t)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status (*GetFMUstate_t)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*SetFMUstate_t)(fmi2Component, fmi2FMUstate);
typedef fmi2Status (*FreeFMUstate_t)(fmi2Component, fmi2FMUstate *);
typedef const char *(*GetVersion_t)(void);

static const char *ALL[] = {
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate", "fmi2FreeInstance",
    "fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
    "fmi2Reset", "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal",
    "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
    "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative", "fmi2EnterEventMode", "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode", "fmi2CompletedIntegratorStep", "fmi2SetTime", "fmi2SetContinuousStates",
    "fmi2GetDerivatives", "fmi2GetEventIndicators", "fmi2GetContinuousStates",
    "fmi2GetNominalsOfContinuousStates", "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives",
    "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus", "fmi2GetStringStatus",
};

static int n_logged = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list ap;
    (void)env;
    n_logged++;
    fprintf(stderr, "[%s|%d|%s] ", name ? name : "?", (int)status, category ? category : "?");
    va_start(ap, message);
    vfprintf(stderr, message, ap);
    va_end(ap);
    fputc('\n', stderr);
}

#define CHECK(call)                                                                  \
    do {                                                                             \
        fmi2Status s_ = (call);                                                      \
        if (s_ != fmi2OK) {                                                          \
            fprintf(stderr, "FAILED: %s returned %d (line %d)\n", #call, (int)s_, __LINE__); \
            return 1;                                                                \
        }                                                                            \
    } while (0)

int main(int argc, char **argv) {
    if (argc != 6) {
        fprintf(stderr, "usage: %s SO_PATH GUID SCENARIO N_STEPS STEP_SIZE\n", argv[0]);
        return 2;
    }
    const char *so = argv[1], *guid = argv[2], *scenario = argv[3];
    int n = atoi(argv[4]);
    double h = atof(argv[5]);

    void *lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 1;
    }
    for (size_t i = 0; i < sizeof ALL / sizeof ALL[0]; i++) {
        if (!dlsym(lib, ALL[i])) {
            fprintf(stderr, "missing symbol %s\n", ALL[i]);
            return 1;
        }
    }
    printf("symbols %zu\n", sizeof ALL / sizeof ALL[0]);

    Instantiate_t instantiate = (Instantiate_t)dlsym(lib, "fmi2Instantiate");
    FreeInstance_t free_instance = (FreeInstance_t)dlsym(lib, "fmi2FreeInstance");
    SetupExperiment_t setup = (SetupExperiment_t)dlsym(lib, "fmi2SetupExperiment");
    Component_t enter = (Component_t)dlsym(lib, "fmi2EnterInitializationMode");
    Component_t exit_ = (Component_t)dlsym(lib, "fmi2ExitInitializationMode");
    Component_t terminate = (Component_t)dlsym(lib, "fmi2Terminate");
    GetReal_t get_real = (GetReal_t)dlsym(lib, "fmi2GetReal");
    GetInteger_t get_integer = (GetInteger_t)dlsym(lib, "fmi2GetInteger");
    GetString_t get_string = (GetString_t)dlsym(lib, "fmi2GetString");
    SetString_t set_string = (SetString_t)dlsym(lib, "fmi2SetString");
    DoStep_t do_step = (DoStep_t)dlsym(lib, "fmi2DoStep");
    GetFMUstate_t get_state = (GetFMUstate_t)dlsym(lib, "fmi2GetFMUstate");
    SetFMUstate_t set_state = (SetFMUstate_t)dlsym(lib, "fmi2SetFMUstate");
    FreeFMUstate_t free_state = (FreeFMUstate_t)dlsym(lib, "fmi2FreeFMUstate");
    GetVersion_t get_version = (GetVersion_t)dlsym(lib, "fmi2GetVersion");
    printf("version %s\n", get_version());

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};

    /* wrong GUID → NULL, with a logged message */
    int before = n_logged;
    fmi2Component bad = instantiate("bad", fmi2CoSimulation, "{00000000-0000-0000-0000-000000000000}", "", &cb, 0, 0);
    if (bad != NULL || n_logged == before) {
        fprintf(stderr, "wrong GUID was not refused with a message\n");
        return 1;
    }
    printf("wrong_guid refused\n");

    fmi2Component c = instantiate("c-importer", fmi2CoSimulation, guid, "", &cb, 0, 0);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate returned NULL\n");
        return 1;
    }
    const fmi2ValueReference vr_scenario = 0, vr_probe_names = 522;
    const fmi2ValueReference vr_reals[] = {400, 201, 203, 207}; /* probe_1, tool_force, kinetic_energy, engine_time */
    const fmi2ValueReference vr_broken = 300;
    CHECK(set_string(c, &vr_scenario, 1, &scenario));
    CHECK(setup(c, 0, 0.0, 0.0, 0, 0.0));
    CHECK(enter(c));
    CHECK(exit_(c));
    fmi2String names = NULL;
    CHECK(get_string(c, &vr_probe_names, 1, &names));
    printf("probe_names %s\n", names);

    fmi2Real v[4];
    fmi2Integer broken = 0;
    fmi2FMUstate mid = NULL;
    double t = 0.0, mid_t = 0.0, after[4] = {0, 0, 0, 0};
    int half = n / 2;
    for (int k = 0; k < n; k++) {
        if (k == half) {
            CHECK(get_state(c, &mid));
            mid_t = t;
        }
        double next = (k + 1) * h; /* the same communication points as the Python reference */
        CHECK(do_step(c, t, next - t, 1));
        t = next;
        CHECK(get_real(c, vr_reals, 4, v));
        CHECK(get_integer(c, &vr_broken, 1, &broken));
        printf("probe_1 %d %.17g\n", k + 1, v[0]);
        printf("outputs %d %.17g %.17g %.17g %d\n", k + 1, v[1], v[2], v[3], broken);
    }
    memcpy(after, v, sizeof after);
    /* roll back to the middle and redo the second half: must end bit-identically */
    CHECK(set_state(c, mid));
    t = mid_t;
    for (int k = half; k < n; k++) {
        double next = (k + 1) * h;
        CHECK(do_step(c, t, next - t, 1));
        t = next;
    }
    CHECK(get_real(c, vr_reals, 4, v));
    if (memcmp(v, after, sizeof after) != 0) {
        fprintf(stderr, "state roundtrip differs: %.17g vs %.17g\n", v[0], after[0]);
        return 1;
    }
    printf("state_roundtrip ok\n");
    CHECK(free_state(c, &mid));
    CHECK(terminate(c));
    free_instance(c);
    dlclose(lib);
    printf("done\n");
    return 0;
}
