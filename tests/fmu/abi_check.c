/* ABI conformance of an FMU's shared library (MaizeLab.so, MaizeDrive.so, ...) with the
 * standard's own headers (FMI 2.0 fmi2Functions.h, fmi2FunctionTypes.h, fmi2TypesPlatform.h,
 * as shipped by the pinned fmpy).
 *
 * Compiled and run by tests/fmu/test_abi.py with -std=c11 -Wall -Wextra -pedantic -Werror:
 *
 * 1. fmi2-exports.h (a copy of the FMU's <NAME>.fmi2-exports.h, written by build-fmu from the
 *    same Rust table the fmi2_export! macro makes the symbols from) redeclares every export with the C types its Rust
 *    signature resolves to. A redeclaration that differs from the header's (argument count,
 *    an argument's or the result's type, const-ness of a pointee) is a "conflicting types"
 *    error; its _Static_asserts check struct layouts and enum values from the Rust side.
 * 2. Every function of the standard is assigned to the header's fmi2...TYPE pointer, and the
 *    program is linked against the FMU's .so: a function the binary does not define is an
 *    undefined reference; an export the standard does not have is an undeclared ...TYPE.
 * 3. At run time fmi2GetVersion and fmi2GetTypesPlatform give the header's strings. */
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2-exports.h"

/* The standard's 44 functions (fmi2Functions.h), through the header's pointer types. */
#define FMI2_STANDARD(X) \
    X(fmi2GetTypesPlatform) X(fmi2GetVersion) X(fmi2SetDebugLogging) X(fmi2Instantiate) \
    X(fmi2FreeInstance) X(fmi2SetupExperiment) X(fmi2EnterInitializationMode) \
    X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset) X(fmi2GetReal) X(fmi2GetInteger) \
    X(fmi2GetBoolean) X(fmi2GetString) X(fmi2SetReal) X(fmi2SetInteger) X(fmi2SetBoolean) \
    X(fmi2SetString) X(fmi2GetFMUstate) X(fmi2SetFMUstate) X(fmi2FreeFMUstate) \
    X(fmi2SerializedFMUstateSize) X(fmi2SerializeFMUstate) X(fmi2DeSerializeFMUstate) \
    X(fmi2GetDirectionalDerivative) X(fmi2EnterEventMode) X(fmi2NewDiscreteStates) \
    X(fmi2EnterContinuousTimeMode) X(fmi2CompletedIntegratorStep) X(fmi2SetTime) \
    X(fmi2SetContinuousStates) X(fmi2GetDerivatives) X(fmi2GetEventIndicators) \
    X(fmi2GetContinuousStates) X(fmi2GetNominalsOfContinuousStates) \
    X(fmi2SetRealInputDerivatives) X(fmi2GetRealOutputDerivatives) X(fmi2DoStep) \
    X(fmi2CancelStep) X(fmi2GetStatus) X(fmi2GetRealStatus) X(fmi2GetIntegerStatus) \
    X(fmi2GetBooleanStatus) X(fmi2GetStringStatus)

#define POINTER(name) static name##TYPE *const p_##name = name;
FMI2_STANDARD(POINTER)

int main(void) {
    int standard = 0, exported = 0, missing = 0;
#define COUNT(name) standard++; if (!p_##name) { printf("missing %s\n", #name); missing++; }
    FMI2_STANDARD(COUNT)
    /* every name of the Rust table must be a standard function with a ...TYPE */
#define EXPORTED(name) { name##TYPE *p = name; exported += p != NULL; }
    MAIZEDEM_FMI2_EXPORTS(EXPORTED)
    printf("standard %d exported %d missing %d\n", standard, exported, missing);
    printf("version %s platform %s\n", fmi2GetVersion(), fmi2GetTypesPlatform());
    if (strcmp(fmi2GetVersion(), fmi2Version) != 0 || strcmp(fmi2GetTypesPlatform(), fmi2TypesPlatform) != 0) {
        printf("version or platform differ from the header's %s %s\n", fmi2Version, fmi2TypesPlatform);
        return 1;
    }
    return (missing == 0 && standard == 44 && exported == MAIZEDEM_FMI2_EXPORT_COUNT && exported == 44) ? 0 : 1;
}
