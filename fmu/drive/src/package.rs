//! `MaizeDrive.fmu`: documentation/index.html (the model's rules) and the archive, written by
//! the shared [`maizedem_fmi2::package`] (data/drive.toml goes along as
//! `resources/drive.toml`, the provenance of every default).

use std::path::{Path, PathBuf};

use maizedem_fmi2::package;

use crate::model::{MaizeDrive, DEFAULT_MAX_SUBSTEPS};
use crate::params::DATA;

/// Library name of the MaizeDrive cdylib (crate maizedem-fmu-drive-cdylib).
pub const LIB_NAME: &str = "maizedem_fmu_drive_cdylib";

const RULES: &str = r#"
<h2>Model</h2>
<p>An electric stalk-roller drive (no physics shared with the DEM engine). The roller shaft (inertia
<i>J</i> = roller_inertia + gear_ratio&sup2; motor_inertia, viscous loss <i>b</i>&omega;) is driven through an ideal gear
(ratio <i>i</i>) by an inverter-fed PMSM whose torque is the PI command limited by its speed&ndash;torque curve:
constant peak torque up to motor_base_speed, constant power above it, no torque from motor_max_speed on. The PI speed
controller (gains kp, ki at the roller) has back-calculation anti-windup with tracking time anti_windup_time:</p>
<pre>
e = r - w,  u = kp e + x_i,  tau_m = clamp(u/i, +-tau_lim(i w)),  tau_d = i tau_m
J dw/dt = tau_d - tau_L - b w,       dx_i/dt = ki e + (tau_d - u)/T_t
</pre>
<p>The load torque <code>load_torque</code> (N&middot;m, positive opposing positive rotation) and the set-point
<code>speed_setpoint</code> (rad/s) are held over a communication step. Energies are integrated with the state:
<code>motor_mechanical_energy = load_work + friction_loss + &Delta;shaft_kinetic_energy</code> to the integrator's error
(<code>energy_residual</code>), <code>motor_electrical_energy = motor_mechanical_energy + copper_loss</code>.</p>
<h2>Communication steps</h2>
<p>A step <i>h</i> is taken as n = ceil(h/max_step &minus; 1e-9) equal classical RK4 sub-steps (any <i>h</i> &gt; 0;
canHandleVariableCommunicationStepSize = true). More than <code>max_substeps</code> (default MAX_SUBSTEPS) sub-steps:
fmi2Discard, nothing computed. A state that becomes non-finite: fmi2Discard, the FMU stays at the start of the step.</p>
<h2>Errors</h2>
<p>NaN or infinite Reals are refused by fmi2SetReal (fmi2Error naming the variable). A parameter out of range (gear_ratio,
speeds, max_step &le; 0; inertias, torques, gains, losses &lt; 0) is refused when set; a set that cannot run
(motor_max_speed &lt; motor_base_speed, zero total inertia) at fmi2EnterInitializationMode / fmi2ExitInitializationMode.
A set-point the motor cannot reach (|gear_ratio &times; speed_setpoint| &gt; motor_max_speed) is refused with fmi2Error;
negative set-points (reversing) are allowed. The state machine, logging and FMU state rules are those of the shared
maizedem fmi2 layer (see MaizeLab's documentation); the FMU state holds the parameters, inputs, the ODE state and the
energies (206 bytes of model state).</p>
<p>Parameter defaults and their sources: <code>resources/drive.toml</code> (data/drive.toml of maizedem).</p>
"#;

/// Write `<out_dir>/MaizeDrive.fmu` from the cdylib at `so`. Returns its path.
pub fn write_fmu(so: &Path, out_dir: &Path) -> Result<PathBuf, String> {
    let rules = RULES.replace("MAX_SUBSTEPS", &DEFAULT_MAX_SUBSTEPS.to_string());
    let doc = package::documentation::<MaizeDrive>(&rules, "");
    package::write_fmu::<MaizeDrive>(so, out_dir, &doc, &[("resources/drive.toml".to_string(), DATA.as_bytes().to_vec())])
}
