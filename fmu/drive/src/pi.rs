//! The PI speed controller with back-calculation anti-windup (Åström & Hägglund): command
//! u = k_p e + x_i, and dx_i/dt = k_i e + (u_applied − u)/T_t, so that while the actuator is
//! at its limit (u_applied ≠ u) the integral is pulled back towards what the actuator delivers
//! instead of winding up; T_t = 0 switches the correction off (a plain PI that winds up).

/// The command (N·m at the roller) for speed error `e` (rad/s) and integral state `x_i`.
pub fn command(kp: f64, e: f64, x_i: f64) -> f64 {
    kp * e + x_i
}

/// dx_i/dt for error `e`, the command `u` and the torque the actuator applied `applied`.
pub fn integral_rate(ki: f64, e: f64, u: f64, applied: f64, tracking_time: f64) -> f64 {
    if tracking_time > 0.0 {
        ki * e + (applied - u) / tracking_time
    } else {
        ki * e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn back_calculation_only_acts_in_saturation() {
        assert_eq!(command(2.0, 3.0, 1.0), 7.0);
        assert_eq!(integral_rate(5.0, 1.0, 7.0, 7.0, 0.1), 5.0);
        assert!((integral_rate(5.0, 1.0, 7.0, 4.0, 0.1) - (5.0 - 30.0)).abs() < 1e-12);
        assert_eq!(integral_rate(5.0, 1.0, 7.0, 4.0, 0.0), 5.0);
    }
}
