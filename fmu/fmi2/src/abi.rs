//! C prototypes of the exported fmi2 functions, generated from the same table the
//! [`fmi2_export!`](crate::fmi2_export) macro defines the symbols from
//! ([`fmi2_function_table!`](crate::fmi2_function_table)), so that a C compiler can check
//! them against the standard's own `fmi2Functions.h` (tests/fmu/test_abi.py).
//!
//! Every Rust type is mapped to C through the type it *resolves to* ([`CType`] is implemented
//! for the primitives, pointers and `#[repr(C)]` types, not for the aliases of types.rs):
//! `Real` is `f64`, so it is written `double`; were it changed to `f32`, the prototype would
//! say `float` and conflict with the header's `fmi2Real`. [`c_checks`] adds the layout of the
//! structs and the values of the enums, taken from the Rust side, as `_Static_assert`s.
//!
//! build-fmu writes [`c_header`] next to every .fmu (`<modelIdentifier>.fmi2-exports.h`).

#![allow(non_snake_case)]

use std::ffi::{c_char, c_void};
use std::fmt::Write as _;
use std::mem::{offset_of, size_of};

#[allow(unused_imports)]
use super::types::*;

/// The C spelling of a Rust type of the fmi2 signatures.
pub trait CType {
    /// E.g. `double`, `char const *`, `fmi2Status`.
    fn c() -> String;
}

macro_rules! ctype {
    ($($t:ty => $c:expr),* $(,)?) => { $(impl CType for $t { fn c() -> String { $c.to_string() } })* };
}

ctype! {
    () => "void",
    c_void => "void",
    f64 => "double",
    f32 => "float",
    i32 => "int",
    u32 => "unsigned int",
    i64 => "long long",
    u64 => "unsigned long long",
    usize => "size_t",
    u8 => "unsigned char",
    Status => "fmi2Status",
    FmuType => "fmi2Type",
    StatusKind => "fmi2StatusKind",
    CallbackFunctions => "fmi2CallbackFunctions",
    EventInfo => "fmi2EventInfo",
}

// `c_char` is `i8` on x86_64 and `u8` on aarch64 Linux: `char` is whichever it is (the API
// uses no other 8-bit integer, so this cannot hide a `signed char`/`unsigned char` mix-up
// that matters to the ABI).
#[cfg(not(any(target_arch = "aarch64", target_arch = "arm")))]
ctype! { i8 => "char" }
#[cfg(any(target_arch = "aarch64", target_arch = "arm"))]
impl CType for i8 {
    fn c() -> String {
        "signed char".into()
    }
}
const _: () = assert!(size_of::<c_char>() == 1);

impl<T: CType> CType for *const T {
    fn c() -> String {
        format!("{} const *", T::c())
    }
}
impl<T: CType> CType for *mut T {
    fn c() -> String {
        format!("{} *", T::c())
    }
}

fn fn_ptr(ret: String, args: &[String], variadic: bool) -> String {
    let mut a = args.join(", ");
    if variadic {
        a.push_str(", ...");
    }
    format!("{ret} (*)({a})")
}

impl<R: CType, A: CType> CType for Option<unsafe extern "C" fn(A) -> R> {
    fn c() -> String {
        fn_ptr(R::c(), &[A::c()], false)
    }
}
impl<R: CType, A: CType, B: CType> CType for Option<unsafe extern "C" fn(A, B) -> R> {
    fn c() -> String {
        fn_ptr(R::c(), &[A::c(), B::c()], false)
    }
}
impl<R: CType, A: CType, B: CType, C: CType, D: CType, E: CType> CType for Option<unsafe extern "C" fn(A, B, C, D, E, ...) -> R> {
    fn c() -> String {
        fn_ptr(R::c(), &[A::c(), B::c(), C::c(), D::c(), E::c()], true)
    }
}

/// `RET NAME(TYPE arg, ...);`
fn prototype(name: &str, ret: String, args: &[(&str, String)]) -> String {
    let a: Vec<String> = args.iter().map(|(n, t)| format!("{t} {n}")).collect();
    let a = if a.is_empty() { "void".to_string() } else { a.join(", ") };
    format!("{ret} {name}({a});")
}

macro_rules! from_table {
    ($( $(#[$meta:meta])* fn $name:ident ( $($arg:ident : $ty:ty),* ) $(-> $ret:ty)? = $body:expr; )*) => {
        /// Every exported fmi2 function, in the table's order.
        pub const NAMES: &[&str] = &[$(stringify!($name)),*];

        /// (name, C prototype) of every exported fmi2 function.
        #[allow(unused_parens)]
        pub fn prototypes() -> Vec<(&'static str, String)> {
            vec![$(
                (stringify!($name), prototype(stringify!($name), <($($ret)?) as CType>::c(), &[$((stringify!($arg), <$ty as CType>::c())),*]))
            ),*]
        }
    };
}

crate::fmi2_function_table!(from_table);

/// `_Static_assert`s of what the prototypes cannot say: the layout of the structs, the
/// values of the enums and constants, the sizes of the enums (all from the Rust side).
pub fn c_checks() -> Vec<String> {
    let mut v = Vec::new();
    let mut sa = |cond: String| v.push(format!("_Static_assert({cond}, \"{}\");", cond.replace('"', "'")));
    sa(format!("sizeof(fmi2Status) == {}", size_of::<Status>()));
    for (name, s) in [
        ("fmi2OK", Status::Ok),
        ("fmi2Warning", Status::Warning),
        ("fmi2Discard", Status::Discard),
        ("fmi2Error", Status::Error),
        ("fmi2Fatal", Status::Fatal),
        ("fmi2Pending", Status::Pending),
    ] {
        sa(format!("{name} == {}", s as i32));
    }
    sa(format!("sizeof(fmi2Type) == {}", size_of::<FmuType>()));
    sa(format!("fmi2ModelExchange == {}", MODEL_EXCHANGE.0));
    sa(format!("fmi2CoSimulation == {}", CO_SIMULATION.0));
    sa(format!("sizeof(fmi2StatusKind) == {}", size_of::<StatusKind>()));
    for (name, k) in [
        ("fmi2DoStepStatus", status_kind::DO_STEP_STATUS),
        ("fmi2PendingStatus", status_kind::PENDING_STATUS),
        ("fmi2LastSuccessfulTime", status_kind::LAST_SUCCESSFUL_TIME),
        ("fmi2Terminated", status_kind::TERMINATED),
    ] {
        sa(format!("{name} == {k}"));
    }
    sa(format!("fmi2True == {TRUE}"));
    sa(format!("fmi2False == {FALSE}"));
    macro_rules! fields {
        ($s:ty, $c:literal: $($f:ident = $cf:ident),*) => {
            sa(format!("sizeof({}) == {}", $c, size_of::<$s>()));
            $(
                sa(format!("offsetof({}, {}) == {}", $c, stringify!($cf), offset_of!($s, $f)));
                sa(format!(
                    "__builtin_types_compatible_p(__typeof__((({} *)0)->{}), {})",
                    $c,
                    stringify!($cf),
                    field_type(&<$s>::default_field_types(), stringify!($f))
                ));
            )*
        };
    }
    fields!(CallbackFunctions, "fmi2CallbackFunctions":
        logger = logger, allocate_memory = allocateMemory, free_memory = freeMemory,
        step_finished = stepFinished, component_environment = componentEnvironment);
    fields!(EventInfo, "fmi2EventInfo":
        new_discrete_states_needed = newDiscreteStatesNeeded, terminate_simulation = terminateSimulation,
        nominals_of_continuous_states_changed = nominalsOfContinuousStatesChanged,
        values_of_continuous_states_changed = valuesOfContinuousStatesChanged,
        next_event_time_defined = nextEventTimeDefined, next_event_time = nextEventTime);
    v
}

fn field_type(types: &[(&str, String)], f: &str) -> String {
    types.iter().find(|(n, _)| *n == f).map(|(_, t)| t.clone()).unwrap_or_else(|| panic!("no field {f}"))
}

/// The C types of the fields of a `#[repr(C)]` struct of types.rs, from the Rust field types.
trait FieldTypes {
    fn default_field_types() -> Vec<(&'static str, String)>;
}

/// The C type of a struct field, from a function that names the field's type.
fn ty_of<T: CType, S>(_: fn(&S) -> &T) -> String {
    T::c()
}

impl FieldTypes for CallbackFunctions {
    fn default_field_types() -> Vec<(&'static str, String)> {
        vec![
            ("logger", ty_of(|s: &CallbackFunctions| &s.logger)),
            ("allocate_memory", ty_of(|s: &CallbackFunctions| &s.allocate_memory)),
            ("free_memory", ty_of(|s: &CallbackFunctions| &s.free_memory)),
            ("step_finished", ty_of(|s: &CallbackFunctions| &s.step_finished)),
            ("component_environment", ty_of(|s: &CallbackFunctions| &s.component_environment)),
        ]
    }
}

impl FieldTypes for EventInfo {
    fn default_field_types() -> Vec<(&'static str, String)> {
        vec![
            ("new_discrete_states_needed", ty_of(|s: &EventInfo| &s.new_discrete_states_needed)),
            ("terminate_simulation", ty_of(|s: &EventInfo| &s.terminate_simulation)),
            ("nominals_of_continuous_states_changed", ty_of(|s: &EventInfo| &s.nominals_of_continuous_states_changed)),
            ("values_of_continuous_states_changed", ty_of(|s: &EventInfo| &s.values_of_continuous_states_changed)),
            ("next_event_time_defined", ty_of(|s: &EventInfo| &s.next_event_time_defined)),
            ("next_event_time", ty_of(|s: &EventInfo| &s.next_event_time)),
        ]
    }
}

/// The C text: a redeclaration of every exported function with the C types its Rust
/// signature resolves to, and the layout checks. To be included after the standard's
/// `fmi2Functions.h` (and `<stddef.h>`): a prototype that disagrees with the header is a
/// "conflicting types" compile error.
pub fn c_header(model_identifier: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "/* {model_identifier}: generated by build-fmu (maizedem-fmi2 {}) from the fmi2_export! table", env!("CARGO_PKG_VERSION"));
    let _ = writeln!(s, " * (fmu/fmi2/src/export.rs, fmu/fmi2/src/abi.rs): the exported functions with the C types");
    let _ = writeln!(s, " * their Rust signatures resolve to. Include after fmi2Functions.h. */");
    let _ = writeln!(s, "#define MAIZEDEM_FMI2_EXPORT_COUNT {}", NAMES.len());
    for (_, p) in prototypes() {
        let _ = writeln!(s, "{p}");
    }
    for c in c_checks() {
        let _ = writeln!(s, "{c}");
    }
    let _ = writeln!(s, "#define MAIZEDEM_FMI2_EXPORTS(X) \\");
    for n in NAMES {
        let _ = writeln!(s, "    X({n}) \\");
    }
    let _ = writeln!(s);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prototypes_are_the_standard_spelling_in_c_types() {
        let p: std::collections::HashMap<_, _> = prototypes().into_iter().collect();
        assert_eq!(p.len(), 44);
        assert_eq!(NAMES.len(), 44);
        assert_eq!(p["fmi2DoStep"], "fmi2Status fmi2DoStep(void * c, double t, double h, int no_set_prior);");
        assert_eq!(p["fmi2FreeInstance"], "void fmi2FreeInstance(void * c);");
        assert_eq!(p["fmi2GetVersion"], "char const * fmi2GetVersion(void);");
        assert_eq!(
            p["fmi2SetString"],
            "fmi2Status fmi2SetString(void * c, unsigned int const * vr, size_t n, char const * const * v);"
        );
        assert!(p["fmi2Instantiate"].contains("fmi2Type fmu_type"), "{}", p["fmi2Instantiate"]);
        assert!(p["fmi2GetStatus"].contains("fmi2StatusKind kind, fmi2Status * v"), "{}", p["fmi2GetStatus"]);
        let h = c_header("X");
        assert!(h.contains("__typeof__(((fmi2CallbackFunctions *)0)->logger), void (*)(void *, char const *, fmi2Status, char const *, char const *, ...))"), "{h}");
    }
}
