//! [`fmi2_export!`](crate::fmi2_export): the exported `extern "C"` fmi2 symbols of one model.

/// Export every function of FMI 2.0 (common, Co-Simulation and Model Exchange) for the model
/// type `$m`, as `#[no_mangle] extern "C"` symbols with the signatures of
/// `fmi2FunctionTypes.h`. Functions this FMU does not support log why and return fmi2Error.
/// Invoke once per cdylib.
#[macro_export]
macro_rules! fmi2_export {
    ($m:ty) => {
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        mod fmi2_exports {
            use $crate::fmi2::api;
            use $crate::fmi2::types::*;
            use std::ffi::{c_char, c_int};
            type M = $m;

            const ME: &str = "this is a Co-Simulation FMU; Model Exchange functions are not provided";

            /// fmi2GetTypesPlatform
            #[no_mangle]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                api::get_types_platform()
            }
            /// fmi2GetVersion
            #[no_mangle]
            pub extern "C" fn fmi2GetVersion() -> *const c_char {
                api::get_version()
            }
            /// fmi2SetDebugLogging
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetDebugLogging(c: Component, on: Boolean, n: usize, cats: *const FmiString) -> Status {
                api::set_debug_logging::<M>(c, on, n, cats)
            }
            /// fmi2Instantiate
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: FmiString,
                fmu_type: c_int,
                guid: FmiString,
                resources: FmiString,
                functions: *const CallbackFunctions,
                visible: Boolean,
                logging_on: Boolean,
            ) -> Component {
                api::instantiate::<M>(name, fmu_type, guid, resources, functions, visible, logging_on)
            }
            /// fmi2FreeInstance
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeInstance(c: Component) {
                api::free_instance::<M>(c)
            }
            /// fmi2SetupExperiment
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: Component,
                tol_def: Boolean,
                tol: Real,
                start: Real,
                stop_def: Boolean,
                stop: Real,
            ) -> Status {
                api::setup_experiment::<M>(c, tol_def, tol, start, stop_def, stop)
            }
            /// fmi2EnterInitializationMode
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Component) -> Status {
                api::enter_initialization_mode::<M>(c)
            }
            /// fmi2ExitInitializationMode
            #[no_mangle]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Component) -> Status {
                api::exit_initialization_mode::<M>(c)
            }
            /// fmi2Terminate
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Terminate(c: Component) -> Status {
                api::terminate::<M>(c)
            }
            /// fmi2Reset
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Reset(c: Component) -> Status {
                api::reset::<M>(c)
            }
            /// fmi2GetReal
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetReal(c: Component, vr: *const ValueReference, n: usize, v: *mut Real) -> Status {
                api::get_real::<M>(c, vr, n, v)
            }
            /// fmi2GetInteger
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetInteger(c: Component, vr: *const ValueReference, n: usize, v: *mut Integer) -> Status {
                api::get_integer::<M>(c, vr, n, v)
            }
            /// fmi2GetBoolean
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBoolean(c: Component, vr: *const ValueReference, n: usize, v: *mut Boolean) -> Status {
                api::get_boolean::<M>(c, vr, n, v)
            }
            /// fmi2GetString
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetString(c: Component, vr: *const ValueReference, n: usize, v: *mut FmiString) -> Status {
                api::get_string::<M>(c, vr, n, v)
            }
            /// fmi2SetReal
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetReal(c: Component, vr: *const ValueReference, n: usize, v: *const Real) -> Status {
                api::set_real::<M>(c, vr, n, v)
            }
            /// fmi2SetInteger
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetInteger(c: Component, vr: *const ValueReference, n: usize, v: *const Integer) -> Status {
                api::set_integer::<M>(c, vr, n, v)
            }
            /// fmi2SetBoolean
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetBoolean(c: Component, vr: *const ValueReference, n: usize, v: *const Boolean) -> Status {
                api::set_boolean::<M>(c, vr, n, v)
            }
            /// fmi2SetString
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetString(c: Component, vr: *const ValueReference, n: usize, v: *const FmiString) -> Status {
                api::set_string::<M>(c, vr, n, v)
            }
            /// fmi2GetFMUstate
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetFMUstate(c: Component, s: *mut FmuState) -> Status {
                api::get_fmu_state::<M>(c, s)
            }
            /// fmi2SetFMUstate
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetFMUstate(c: Component, s: FmuState) -> Status {
                api::set_fmu_state::<M>(c, s)
            }
            /// fmi2FreeFMUstate
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeFMUstate(c: Component, s: *mut FmuState) -> Status {
                api::free_fmu_state::<M>(c, s)
            }
            /// fmi2SerializedFMUstateSize
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: Component, s: FmuState, size: *mut usize) -> Status {
                api::serialized_fmu_state_size::<M>(c, s, size)
            }
            /// fmi2SerializeFMUstate
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(c: Component, s: FmuState, b: *mut Byte, size: usize) -> Status {
                api::serialize_fmu_state::<M>(c, s, b, size)
            }
            /// fmi2DeSerializeFMUstate
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(c: Component, b: *const Byte, size: usize, s: *mut FmuState) -> Status {
                api::deserialize_fmu_state::<M>(c, b, size, s)
            }
            /// fmi2GetDirectionalDerivative (providesDirectionalDerivative = false)
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: Component,
                _unknown: *const ValueReference,
                _n_unknown: usize,
                _known: *const ValueReference,
                _n_known: usize,
                _dv_known: *const Real,
                _dv_unknown: *mut Real,
            ) -> Status {
                api::unsupported::<M>(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative = false")
            }

            // ---------------------------------------------------------- Model Exchange
            /// fmi2EnterEventMode (Model Exchange)
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterEventMode(c: Component) -> Status {
                api::unsupported::<M>(c, "fmi2EnterEventMode", ME)
            }
            /// fmi2NewDiscreteStates (Model Exchange)
            #[no_mangle]
            pub unsafe extern "C" fn fmi2NewDiscreteStates(c: Component, _info: *mut EventInfo) -> Status {
                api::unsupported::<M>(c, "fmi2NewDiscreteStates", ME)
            }
            /// fmi2EnterContinuousTimeMode (Model Exchange)
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: Component) -> Status {
                api::unsupported::<M>(c, "fmi2EnterContinuousTimeMode", ME)
            }
            /// fmi2CompletedIntegratorStep (Model Exchange)
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
                c: Component,
                _no_set_prior: Boolean,
                _enter_event_mode: *mut Boolean,
                _terminate: *mut Boolean,
            ) -> Status {
                api::unsupported::<M>(c, "fmi2CompletedIntegratorStep", ME)
            }
            /// fmi2SetTime (Model Exchange)
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetTime(c: Component, _t: Real) -> Status {
                api::unsupported::<M>(c, "fmi2SetTime", ME)
            }
            /// fmi2SetContinuousStates (Model Exchange)
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetContinuousStates(c: Component, _x: *const Real, _n: usize) -> Status {
                api::unsupported::<M>(c, "fmi2SetContinuousStates", ME)
            }
            /// fmi2GetDerivatives (Model Exchange)
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDerivatives(c: Component, _dx: *mut Real, _n: usize) -> Status {
                api::unsupported::<M>(c, "fmi2GetDerivatives", ME)
            }
            /// fmi2GetEventIndicators (Model Exchange)
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetEventIndicators(c: Component, _z: *mut Real, _n: usize) -> Status {
                api::unsupported::<M>(c, "fmi2GetEventIndicators", ME)
            }
            /// fmi2GetContinuousStates (Model Exchange)
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetContinuousStates(c: Component, _x: *mut Real, _n: usize) -> Status {
                api::unsupported::<M>(c, "fmi2GetContinuousStates", ME)
            }
            /// fmi2GetNominalsOfContinuousStates (Model Exchange)
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(c: Component, _x: *mut Real, _n: usize) -> Status {
                api::unsupported::<M>(c, "fmi2GetNominalsOfContinuousStates", ME)
            }

            // ---------------------------------------------------------- Co-Simulation
            /// fmi2SetRealInputDerivatives (canInterpolateInputs = false)
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: Component,
                _vr: *const ValueReference,
                _n: usize,
                _order: *const Integer,
                _v: *const Real,
            ) -> Status {
                api::unsupported::<M>(
                    c,
                    "fmi2SetRealInputDerivatives",
                    "canInterpolateInputs = false: inputs are held constant over a communication step",
                )
            }
            /// fmi2GetRealOutputDerivatives (maxOutputDerivativeOrder = 0)
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: Component,
                _vr: *const ValueReference,
                _n: usize,
                _order: *const Integer,
                _v: *mut Real,
            ) -> Status {
                api::unsupported::<M>(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder = 0")
            }
            /// fmi2DoStep
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DoStep(c: Component, t: Real, h: Real, no_set_prior: Boolean) -> Status {
                api::do_step::<M>(c, t, h, no_set_prior)
            }
            /// fmi2CancelStep
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CancelStep(c: Component) -> Status {
                api::cancel_step::<M>(c)
            }
            /// fmi2GetStatus
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStatus(c: Component, kind: c_int, v: *mut Status) -> Status {
                api::get_status::<M>(c, kind, v)
            }
            /// fmi2GetRealStatus
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealStatus(c: Component, kind: c_int, v: *mut Real) -> Status {
                api::get_real_status::<M>(c, kind, v)
            }
            /// fmi2GetIntegerStatus
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(c: Component, kind: c_int, v: *mut Integer) -> Status {
                api::get_integer_status::<M>(c, kind, v)
            }
            /// fmi2GetBooleanStatus
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Component, kind: c_int, v: *mut Boolean) -> Status {
                api::get_boolean_status::<M>(c, kind, v)
            }
            /// fmi2GetStringStatus
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStringStatus(c: Component, kind: c_int, v: *mut FmiString) -> Status {
                api::get_string_status::<M>(c, kind, v)
            }
        }
        pub use fmi2_exports::*;
    };
}

/// Names of every fmi2 function the macro exports (44: common, Model Exchange, Co-Simulation).
pub const EXPORTED: &[&str] = &[
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2EnterEventMode",
    "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep",
    "fmi2SetTime",
    "fmi2SetContinuousStates",
    "fmi2GetDerivatives",
    "fmi2GetEventIndicators",
    "fmi2GetContinuousStates",
    "fmi2GetNominalsOfContinuousStates",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];
