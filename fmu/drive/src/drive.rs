//! The drivetrain as one ODE and its fixed-step integrator: the roller shaft (inertia
//! J = J_roller + i² J_motor at the roller, viscous loss b ω) driven through the gear (ratio i,
//! ideal) by the motor ([`crate::motor`]) under the PI speed controller ([`crate::pi`]), against
//! the load torque τ_L of the plant (positive opposing positive rotation):
//!
//! ```text
//! e = r − ω,  u = k_p e + x_i,  τ_m = clamp(u/i, ±τ_lim(i ω)),  τ_d = i τ_m
//! J dω/dt = τ_d − τ_L − b ω
//! dx_i/dt = k_i e + (τ_d − u)/T_t
//! dθ/dt = ω,  dW_mech/dt = τ_d ω,  dW_load/dt = τ_L ω,  dW_fric/dt = b ω²,  dE_cu/dt = c_cu τ_m²
//! ```
//!
//! The energies are integrated with the state (one RK4 over the whole vector), so
//! W_mech = W_load + W_fric + ½J(ω² − ω₀²) holds to the integrator's error (O(Δt⁴)), and the
//! electrical energy is E_el = W_mech + E_cu. A communication step h is taken as
//! n = ceil(h/max_step − 1e-9) equal RK4 sub-steps with the inputs held.

use crate::motor;
use crate::params::Params;
use crate::pi;

/// Indices of the state vector.
pub const OMEGA: usize = 0;
/// PI integral state (N·m at the roller).
pub const XI: usize = 1;
/// Roller angle (rad).
pub const THETA: usize = 2;
/// Mechanical work of the motor (J).
pub const W_MECH: usize = 3;
/// Work delivered to the load ∫τ_L ω dt (J).
pub const W_LOAD: usize = 4;
/// Viscous loss (J).
pub const W_FRIC: usize = 5;
/// Copper loss (J).
pub const E_CU: usize = 6;
/// Length of the state vector.
pub const N: usize = 7;

/// The state vector.
pub type State = [f64; N];

/// The inputs held over a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inputs {
    /// Load torque at the roller (N·m, positive opposing positive rotation).
    pub load_torque: f64,
    /// Speed set-point (rad/s at the roller).
    pub setpoint: f64,
}

/// What the drive does at one state and input: the algebraic quantities of the ODE.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Eval {
    /// Speed error r − ω (rad/s).
    pub error: f64,
    /// Controller command u (N·m at the roller).
    pub command: f64,
    /// Motor torque τ_m (N·m, motor shaft).
    pub motor_torque: f64,
    /// Motor torque limit at this speed (N·m, motor shaft).
    pub torque_limit: f64,
    /// Drive torque at the roller τ_d = i τ_m (N·m).
    pub drive_torque: f64,
    /// Whether the command exceeds the limit.
    pub saturated: bool,
}

/// The algebraic part at `y`, `u`.
pub fn eval(p: &Params, y: &State, u: Inputs) -> Eval {
    let omega = y[OMEGA];
    let error = u.setpoint - omega;
    let command = pi::command(p.kp, error, y[XI]);
    let omega_m = p.gear_ratio * omega;
    let torque_limit = motor::torque_limit(omega_m, p.motor_peak_torque, p.motor_base_speed, p.motor_max_speed);
    let wanted = command / p.gear_ratio;
    let motor_torque = motor::torque(wanted, omega_m, p.motor_peak_torque, p.motor_base_speed, p.motor_max_speed);
    Eval { error, command, motor_torque, torque_limit, drive_torque: p.gear_ratio * motor_torque, saturated: wanted.abs() > torque_limit }
}

/// dy/dt.
pub fn rate(p: &Params, y: &State, u: Inputs) -> State {
    let e = eval(p, y, u);
    let omega = y[OMEGA];
    let j = p.total_inertia();
    let mut d = [0.0; N];
    d[OMEGA] = (e.drive_torque - u.load_torque - p.viscous_friction * omega) / j;
    d[XI] = pi::integral_rate(p.ki, e.error, e.command, e.drive_torque, p.anti_windup_time);
    d[THETA] = omega;
    d[W_MECH] = e.drive_torque * omega;
    d[W_LOAD] = u.load_torque * omega;
    d[W_FRIC] = p.viscous_friction * omega * omega;
    d[E_CU] = motor::copper_loss(e.motor_torque, p.copper_loss_coefficient);
    d
}

fn axpy(y: &State, a: f64, k: &State) -> State {
    let mut o = *y;
    for i in 0..N {
        o[i] += a * k[i];
    }
    o
}

/// One classical RK4 step of length `dt`.
pub fn rk4(p: &Params, y: &State, u: Inputs, dt: f64) -> State {
    let k1 = rate(p, y, u);
    let k2 = rate(p, &axpy(y, 0.5 * dt, &k1), u);
    let k3 = rate(p, &axpy(y, 0.5 * dt, &k2), u);
    let k4 = rate(p, &axpy(y, dt, &k3), u);
    let mut o = *y;
    for i in 0..N {
        o[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    o
}

/// Sub-steps a communication step `h` takes: n = ceil(h/max_step − 1e-9) (at least 1).
pub fn substeps(h: f64, max_step: f64) -> f64 {
    (h / max_step - 1e-9).ceil().max(1.0)
}

/// Advance `y` by `h` in `n` equal RK4 sub-steps with the inputs held.
pub fn advance(p: &Params, y: &mut State, u: Inputs, h: f64, n: u64) {
    let dt = h / n as f64;
    for _ in 0..n {
        *y = rk4(p, y, u, dt);
    }
}

/// The initial state: the roller at `initial_speed`, the integral holding it against the
/// viscous loss (so a run started at the set-point stays there without load), the energies 0.
pub fn initial(p: &Params) -> State {
    let mut y = [0.0; N];
    y[OMEGA] = p.initial_speed;
    y[XI] = p.viscous_friction * p.initial_speed;
    y
}

/// Kinetic energy of the shaft, ½ J ω² (J).
pub fn kinetic_energy(p: &Params, y: &State) -> f64 {
    0.5 * p.total_inertia() * y[OMEGA] * y[OMEGA]
}
