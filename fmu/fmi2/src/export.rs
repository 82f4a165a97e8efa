//! [`fmi2_export!`](crate::fmi2_export): the exported `extern "C"` fmi2 symbols of one model,
//! from one table ([`fmi2_function_table!`](crate::fmi2_function_table)) that also gives the
//! C prototypes of [`super::abi`] (checked against the standard's own header).

/// The table of every exported fmi2 function: name, Rust signature, body. Invoked with the
/// path of a macro that receives the rows (`fn NAME(ARG: TYPE, ...) [-> RET] = BODY;`):
/// [`__fmi2_define_exports`](crate::__fmi2_define_exports) turns them into the symbols,
/// [`super::abi`] into C prototypes. The bodies name `api`, `M` and `ME`, which the
/// receiving scope provides.
#[doc(hidden)]
#[macro_export]
macro_rules! fmi2_function_table {
    ($($then:tt)*) => {
        $($then)*! {
            /// fmi2GetTypesPlatform
            fn fmi2GetTypesPlatform() -> *const c_char = api::get_types_platform();
            /// fmi2GetVersion
            fn fmi2GetVersion() -> *const c_char = api::get_version();
            /// fmi2SetDebugLogging
            fn fmi2SetDebugLogging(c: Component, on: Boolean, n: usize, cats: *const FmiString) -> Status = api::set_debug_logging::<M>(c, on, n, cats);
            /// fmi2Instantiate
            fn fmi2Instantiate(name: FmiString, fmu_type: FmuType, guid: FmiString, resources: FmiString, functions: *const CallbackFunctions, visible: Boolean, logging_on: Boolean) -> Component = api::instantiate::<M>(name, fmu_type, guid, resources, functions, visible, logging_on);
            /// fmi2FreeInstance
            fn fmi2FreeInstance(c: Component) = api::free_instance::<M>(c);
            /// fmi2SetupExperiment
            fn fmi2SetupExperiment(c: Component, tol_def: Boolean, tol: Real, start: Real, stop_def: Boolean, stop: Real) -> Status = api::setup_experiment::<M>(c, tol_def, tol, start, stop_def, stop);
            /// fmi2EnterInitializationMode
            fn fmi2EnterInitializationMode(c: Component) -> Status = api::enter_initialization_mode::<M>(c);
            /// fmi2ExitInitializationMode
            fn fmi2ExitInitializationMode(c: Component) -> Status = api::exit_initialization_mode::<M>(c);
            /// fmi2Terminate
            fn fmi2Terminate(c: Component) -> Status = api::terminate::<M>(c);
            /// fmi2Reset
            fn fmi2Reset(c: Component) -> Status = api::reset::<M>(c);
            /// fmi2GetReal
            fn fmi2GetReal(c: Component, vr: *const ValueReference, n: usize, v: *mut Real) -> Status = api::get_real::<M>(c, vr, n, v);
            /// fmi2GetInteger
            fn fmi2GetInteger(c: Component, vr: *const ValueReference, n: usize, v: *mut Integer) -> Status = api::get_integer::<M>(c, vr, n, v);
            /// fmi2GetBoolean
            fn fmi2GetBoolean(c: Component, vr: *const ValueReference, n: usize, v: *mut Boolean) -> Status = api::get_boolean::<M>(c, vr, n, v);
            /// fmi2GetString
            fn fmi2GetString(c: Component, vr: *const ValueReference, n: usize, v: *mut FmiString) -> Status = api::get_string::<M>(c, vr, n, v);
            /// fmi2SetReal
            fn fmi2SetReal(c: Component, vr: *const ValueReference, n: usize, v: *const Real) -> Status = api::set_real::<M>(c, vr, n, v);
            /// fmi2SetInteger
            fn fmi2SetInteger(c: Component, vr: *const ValueReference, n: usize, v: *const Integer) -> Status = api::set_integer::<M>(c, vr, n, v);
            /// fmi2SetBoolean
            fn fmi2SetBoolean(c: Component, vr: *const ValueReference, n: usize, v: *const Boolean) -> Status = api::set_boolean::<M>(c, vr, n, v);
            /// fmi2SetString
            fn fmi2SetString(c: Component, vr: *const ValueReference, n: usize, v: *const FmiString) -> Status = api::set_string::<M>(c, vr, n, v);
            /// fmi2GetFMUstate
            fn fmi2GetFMUstate(c: Component, s: *mut FmuState) -> Status = api::get_fmu_state::<M>(c, s);
            /// fmi2SetFMUstate
            fn fmi2SetFMUstate(c: Component, s: FmuState) -> Status = api::set_fmu_state::<M>(c, s);
            /// fmi2FreeFMUstate
            fn fmi2FreeFMUstate(c: Component, s: *mut FmuState) -> Status = api::free_fmu_state::<M>(c, s);
            /// fmi2SerializedFMUstateSize
            fn fmi2SerializedFMUstateSize(c: Component, s: FmuState, size: *mut usize) -> Status = api::serialized_fmu_state_size::<M>(c, s, size);
            /// fmi2SerializeFMUstate
            fn fmi2SerializeFMUstate(c: Component, s: FmuState, b: *mut Byte, size: usize) -> Status = api::serialize_fmu_state::<M>(c, s, b, size);
            /// fmi2DeSerializeFMUstate
            fn fmi2DeSerializeFMUstate(c: Component, b: *const Byte, size: usize, s: *mut FmuState) -> Status = api::deserialize_fmu_state::<M>(c, b, size, s);
            /// fmi2GetDirectionalDerivative (providesDirectionalDerivative = false)
            fn fmi2GetDirectionalDerivative(c: Component, _unknown: *const ValueReference, _n_unknown: usize, _known: *const ValueReference, _n_known: usize, _dv_known: *const Real, _dv_unknown: *mut Real) -> Status = api::unsupported::<M>(c, "fmi2GetDirectionalDerivative", api::DIRECTIONAL_DERIVATIVE, "providesDirectionalDerivative = false");
            /// fmi2EnterEventMode (Model Exchange)
            fn fmi2EnterEventMode(c: Component) -> Status = api::unsupported::<M>(c, "fmi2EnterEventMode", api::MODEL_EXCHANGE_ONLY, ME);
            /// fmi2NewDiscreteStates (Model Exchange)
            fn fmi2NewDiscreteStates(c: Component, _info: *mut EventInfo) -> Status = api::unsupported::<M>(c, "fmi2NewDiscreteStates", api::MODEL_EXCHANGE_ONLY, ME);
            /// fmi2EnterContinuousTimeMode (Model Exchange)
            fn fmi2EnterContinuousTimeMode(c: Component) -> Status = api::unsupported::<M>(c, "fmi2EnterContinuousTimeMode", api::MODEL_EXCHANGE_ONLY, ME);
            /// fmi2CompletedIntegratorStep (Model Exchange)
            fn fmi2CompletedIntegratorStep(c: Component, _no_set_prior: Boolean, _enter_event_mode: *mut Boolean, _terminate: *mut Boolean) -> Status = api::unsupported::<M>(c, "fmi2CompletedIntegratorStep", api::MODEL_EXCHANGE_ONLY, ME);
            /// fmi2SetTime (Model Exchange)
            fn fmi2SetTime(c: Component, _t: Real) -> Status = api::unsupported::<M>(c, "fmi2SetTime", api::MODEL_EXCHANGE_ONLY, ME);
            /// fmi2SetContinuousStates (Model Exchange)
            fn fmi2SetContinuousStates(c: Component, _x: *const Real, _n: usize) -> Status = api::unsupported::<M>(c, "fmi2SetContinuousStates", api::MODEL_EXCHANGE_ONLY, ME);
            /// fmi2GetDerivatives (Model Exchange)
            fn fmi2GetDerivatives(c: Component, _dx: *mut Real, _n: usize) -> Status = api::unsupported::<M>(c, "fmi2GetDerivatives", api::MODEL_EXCHANGE_ONLY, ME);
            /// fmi2GetEventIndicators (Model Exchange)
            fn fmi2GetEventIndicators(c: Component, _z: *mut Real, _n: usize) -> Status = api::unsupported::<M>(c, "fmi2GetEventIndicators", api::MODEL_EXCHANGE_ONLY, ME);
            /// fmi2GetContinuousStates (Model Exchange)
            fn fmi2GetContinuousStates(c: Component, _x: *mut Real, _n: usize) -> Status = api::unsupported::<M>(c, "fmi2GetContinuousStates", api::MODEL_EXCHANGE_ONLY, ME);
            /// fmi2GetNominalsOfContinuousStates (Model Exchange)
            fn fmi2GetNominalsOfContinuousStates(c: Component, _x: *mut Real, _n: usize) -> Status = api::unsupported::<M>(c, "fmi2GetNominalsOfContinuousStates", api::MODEL_EXCHANGE_ONLY, ME);
            /// fmi2SetRealInputDerivatives (canInterpolateInputs = false)
            fn fmi2SetRealInputDerivatives(c: Component, _vr: *const ValueReference, _n: usize, _order: *const Integer, _v: *const Real) -> Status = api::unsupported::<M>(c, "fmi2SetRealInputDerivatives", api::INPUT_DERIVATIVES, "canInterpolateInputs = false: inputs are held constant over a communication step");
            /// fmi2GetRealOutputDerivatives (maxOutputDerivativeOrder = 0)
            fn fmi2GetRealOutputDerivatives(c: Component, _vr: *const ValueReference, _n: usize, _order: *const Integer, _v: *mut Real) -> Status = api::unsupported::<M>(c, "fmi2GetRealOutputDerivatives", api::OUTPUT_DERIVATIVES_STATES, "maxOutputDerivativeOrder = 0");
            /// fmi2DoStep
            fn fmi2DoStep(c: Component, t: Real, h: Real, no_set_prior: Boolean) -> Status = api::do_step::<M>(c, t, h, no_set_prior);
            /// fmi2CancelStep
            fn fmi2CancelStep(c: Component) -> Status = api::cancel_step::<M>(c);
            /// fmi2GetStatus
            fn fmi2GetStatus(c: Component, kind: StatusKind, v: *mut Status) -> Status = api::get_status::<M>(c, kind, v);
            /// fmi2GetRealStatus
            fn fmi2GetRealStatus(c: Component, kind: StatusKind, v: *mut Real) -> Status = api::get_real_status::<M>(c, kind, v);
            /// fmi2GetIntegerStatus
            fn fmi2GetIntegerStatus(c: Component, kind: StatusKind, v: *mut Integer) -> Status = api::get_integer_status::<M>(c, kind, v);
            /// fmi2GetBooleanStatus
            fn fmi2GetBooleanStatus(c: Component, kind: StatusKind, v: *mut Boolean) -> Status = api::get_boolean_status::<M>(c, kind, v);
            /// fmi2GetStringStatus
            fn fmi2GetStringStatus(c: Component, kind: StatusKind, v: *mut FmiString) -> Status = api::get_string_status::<M>(c, kind, v);
        }
    };
}

/// Receives the rows of [`fmi2_function_table!`](crate::fmi2_function_table): one
/// `#[no_mangle] extern "C"` function each.
#[doc(hidden)]
#[macro_export]
macro_rules! __fmi2_define_exports {
    ($( $(#[$meta:meta])* fn $name:ident ( $($arg:ident : $ty:ty),* ) $(-> $ret:ty)? = $body:expr; )*) => {
        $(
            $(#[$meta])*
            #[no_mangle]
            pub unsafe extern "C" fn $name($($arg: $ty),*) $(-> $ret)? {
                $body
            }
        )*
    };
}

/// Export every function of FMI 2.0 (common, Co-Simulation and Model Exchange) for the model
/// type `$m`, as `#[no_mangle] extern "C"` symbols with the signatures of
/// `fmi2FunctionTypes.h`. Functions this FMU does not support log why and return fmi2Error.
/// Invoke once per cdylib.
#[macro_export]
macro_rules! fmi2_export {
    ($m:ty) => {
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        mod fmi2_exports {
            use $crate::api;
            use $crate::types::*;
            #[allow(unused_imports)]
            use std::ffi::{c_char, c_int};
            type M = $m;

            const ME: &str = "this is a Co-Simulation FMU; Model Exchange functions are not provided";

            $crate::fmi2_function_table!($crate::__fmi2_define_exports);
        }
        pub use fmi2_exports::*;
    };
}

/// Names of every fmi2 function the macro exports (44: common, Model Exchange, Co-Simulation),
/// from the same table.
pub const EXPORTED: &[&str] = super::abi::NAMES;
