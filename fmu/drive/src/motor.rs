//! The motor: an inverter-fed permanent-magnet synchronous motor as a torque source with a
//! speed–torque envelope and copper losses (the current loop, kHz, is taken as instantaneous
//! next to the 30 rad/s speed loop).
//!
//! Envelope (both directions of torque and speed, so braking and reversing work):
//! |τ| ≤ τ_peak for |ω_m| ≤ ω_base (constant torque), |τ| ≤ τ_peak ω_base/|ω_m| for
//! ω_base < |ω_m| < ω_max (constant power, field weakening), 0 for |ω_m| ≥ ω_max.
//! Electrical power P_el = τ ω_m + c_cu τ² (copper losses R i² with τ ∝ i).

/// Largest torque magnitude (N·m) the motor gives at motor speed `omega_m` (rad/s).
pub fn torque_limit(omega_m: f64, peak_torque: f64, base_speed: f64, max_speed: f64) -> f64 {
    let w = omega_m.abs();
    if w <= base_speed {
        peak_torque
    } else if w < max_speed {
        peak_torque * base_speed / w
    } else {
        0.0
    }
}

/// The motor torque (N·m): the command clamped to the envelope at `omega_m`.
pub fn torque(command: f64, omega_m: f64, peak_torque: f64, base_speed: f64, max_speed: f64) -> f64 {
    let lim = torque_limit(omega_m, peak_torque, base_speed, max_speed);
    command.clamp(-lim, lim)
}

/// Copper loss (W) at motor torque `tau` (N·m).
pub fn copper_loss(tau: f64, coefficient: f64) -> f64 {
    coefficient * tau * tau
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_is_constant_torque_then_constant_power_then_zero() {
        let (tp, wb, wm) = (20.0, 300.0, 450.0);
        assert_eq!(torque_limit(0.0, tp, wb, wm), 20.0);
        assert_eq!(torque_limit(-300.0, tp, wb, wm), 20.0);
        // constant power tp * wb = 6000 W above the base speed
        for w in [310.0, 400.0, 449.0] {
            assert!((torque_limit(w, tp, wb, wm) * w - 6000.0).abs() < 1e-9);
            assert!((torque_limit(-w, tp, wb, wm) * w - 6000.0).abs() < 1e-9);
        }
        assert_eq!(torque_limit(450.0, tp, wb, wm), 0.0);
        assert_eq!(torque(-50.0, 100.0, tp, wb, wm), -20.0);
        assert_eq!(torque(5.0, 100.0, tp, wb, wm), 5.0);
        assert_eq!(torque(30.0, 400.0, tp, wb, wm), 15.0);
        assert_eq!(copper_loss(-2.0, 3.0), 12.0);
    }
}
