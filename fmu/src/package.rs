//! Packaging of `MaizeLab.fmu`: its rules and built-in scenarios for documentation/index.html;
//! the archive itself is written by the shared [`maizedem_fmi2::package`].

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use maizedem_lab::catalogue;

use crate::fmi2::package;
use crate::fmi2::xml::escape;
use crate::model::{MaizeLab, DEFAULT_MAX_SUBSTEPS};

/// Library name of the MaizeLab cdylib (`libmaizedem_fmu.so`).
pub const LIB_NAME: &str = "maizedem_fmu";

/// The rules of the FMU (shared by documentation/index.html; fmu/README.md says the same).
const RULES: &str = r#"
<h2>Communication steps</h2>
<p>The engine steps at a fixed internal time step <code>dt_used</code> (the <code>dt</code> parameter, or 0 = the
scenario's own: <code>numerics.dt</code>, or <code>dt_safety</code> &times; the stability limit). A communication step
of length <i>h</i> is taken as <b>n = ceil(h/dt_used &minus; 1e-9) equal sub-steps of h/n &le; dt_used</b>, so any
<i>h</i> &gt; 0 is accepted (canHandleVariableCommunicationStepSize = true) and the FMU lands exactly on every
communication point. Inputs are held constant over a communication step (canInterpolateInputs = false).</p>
<ul>
<li><i>h</i> &le; 0, NaN or infinite &rarr; fmi2Error.</li>
<li>A step that needs more than <code>max_substeps</code> sub-steps (default MAX_SUBSTEPS) is refused with fmi2Discard; nothing is
computed, the instance is in state stepFailed at the same time: roll back with fmi2SetFMUstate and use shorter steps.</li>
<li>currentCommunicationPoint must equal the FMU's time (relative tolerance 1e-9); a step may not end after a
defined stopTime &rarr; fmi2Error.</li>
<li>An engine failure inside the step (capacity exceeded, state became non-finite, ...) &rarr; fmi2Discard: the
run stopped at its last good sub-step, fmi2GetRealStatus(fmi2LastSuccessfulTime) tells when; the instance is in
state stepFailed (roll back with fmi2SetFMUstate, or terminate).</li>
</ul>
<h2>Parameters, inputs and outputs</h2>
<ul>
<li><code>scenario</code>: a built-in name or the path of a scenario .toml file (relative to the importer's working directory).</li>
<li><code>overrides</code>: <code>name=value;name=value</code> with the scenario's parameter names
(e.g. <code>bond_class.beam.youngs_modulus=2e9;numerics.dt_safety=0.3</code>), applied with Scenario::set_parameter.</li>
<li><code>seed</code>: seed of the bond-strength stream (negative = the scenario's own).</li>
<li><code>vtk_path</code>, <code>vtk_every</code>: VTK output for ParaView (see below); <code>particle_count</code>,
<code>bond_count</code>: the sizes of the run (the POINTS and LINES counts of the VTK files).</li>
<li><code>input_1..input_8</code>: the scenario's inputs in their order (<code>input_names</code>, <code>input_units</code>).
An input not set before fmi2ExitInitializationMode takes the scenario's start value. Unused slots are ignored.
Setting an input to the value it already has is not re-applied (velocity inputs act as one-shot kinematic changes).</li>
<li><code>probe_1..probe_16</code>: the scenario's probes in their order (<code>probe_names</code>, <code>probe_units</code>);
<code>broken_bonds_class_1..32</code>: its bond classes (<code>class_names</code>). Unused slots read 0.</li>
<li><code>checks</code>: the analytic answers of a verification scenario at <i>t</i> = <code>duration</code>, as
<code>variable=expected:tolerance;...</code> with FMU variable names and an absolute tolerance.</li>
</ul>
<h2>Errors</h2>
<p>Every failure is logged through the importer's logger (category logStatusError, logStatusDiscard, ...) with a
message naming the problem. fmi2Instantiate returns NULL on a wrong GUID, fmuType = fmi2ModelExchange or a missing
logger. fmi2Error puts the instance into state <i>error</i>, as the standard says: then only fmi2Get* (diagnosis),
fmi2SetFMUstate (roll back to a state taken earlier), fmi2Reset, fmi2FreeInstance and the FMU-state functions are
accepted. A call out of the standard's order, an unknown value reference, a NaN/infinite Real, a bad scenario file, a
time step above the stability limit, a capacity exceeded at build and a corrupted serialized state all give fmi2Error.
A panic inside the engine gives fmi2Fatal. Logging never allocates; fmi2DoStep does not allocate (with
<code>vtk_path</code> empty, the default).</p>
<h2>VTK output (ParaView)</h2>
<p>With the String parameter <code>vtk_path</code> set to a file stem (e.g. <code>/tmp/out/sc</code>, relative paths
from the importer's working directory), frame <i>k</i> is written as <code>&lt;vtk_path&gt;_&lt;k&gt;_particles.vtk</code>
(points with radius, type, velocity, force) and <code>&lt;vtk_path&gt;_&lt;k&gt;_bonds.vtk</code> (lines with broken,
class, axial/shear force, tensile stress), the same files as <code>maizedem-run --vtk</code>: <i>k</i> = 0 at
fmi2ExitInitializationMode, then frame <i>k</i> after the (<i>k</i> &times; <code>vtk_every</code>)-th fmi2DoStep
(<code>vtk_every</code> &ge; 1, default 1; a smaller value is refused with fmi2Error when set). The parent directory is
created. A path that cannot be created or written gives fmi2Error naming the path (at fmi2ExitInitializationMode, or
at the fmi2DoStep whose frame failed: that step was computed, roll back with fmi2SetFMUstate). The settings and the
step counter are part of the FMU state, so a rolled-back run rewrites the same frame numbers. <b>Writing a frame
allocates and does file I/O</b>: it is for inspection runs, not real-time co-simulation. Empty (the default) = no
VTK.</p>
<h2>FMU state</h2>
<p>fmi2GetFMUstate/fmi2SetFMUstate/fmi2FreeFMUstate and fmi2SerializedFMUstateSize/fmi2SerializeFMUstate/
fmi2DeSerializeFMUstate are supported: the state holds the parameters, the inputs, the time, the mode and the whole
engine state, so a restored instance continues bit-identically (also in another instance or process). The serialized
form starts with <code>MZFMUST1</code>, carries the GUID and ends with an FNV-1a-64 checksum; a corrupted or foreign
state is rejected with fmi2Error. A state object belongs to the instance that made it (by fmi2GetFMUstate or
fmi2DeSerializeFMUstate): another instance answers it with fmi2Error, and it moves to another instance by
serializing it. fmi2FreeInstance frees the instance's states that were not freed with fmi2FreeFMUstate.</p>
"#;

fn documentation() -> String {
    let rules = RULES.replace("MAX_SUBSTEPS", &DEFAULT_MAX_SUBSTEPS.to_string());
    let mut h = String::new();
    let _ = writeln!(h, "<h2>Built-in scenarios</h2>\n<table><tr><th>scenario</th><th>description</th><th>duration (s)</th><th>inputs</th><th>probes</th></tr>");
    for name in catalogue::builtin_names() {
        match catalogue::builtin(name) {
            Ok(s) => {
                let ins: Vec<String> = s.inputs().iter().enumerate().map(|(i, x)| format!("input_{} = {} ({})", i + 1, x.name, x.unit)).collect();
                let std = [
                    "time",
                    "kinetic_energy",
                    "bond_energy",
                    "contact_energy",
                    "dissipated_energy",
                    "broken_bonds",
                    "contacts",
                    "geometry_contacts",
                    "tool_displacement",
                    "tool_force",
                    "tool_work",
                ];
                let probes: Vec<String> = s
                    .outputs()
                    .iter()
                    .filter(|o| !std.contains(&o.name.as_str()) && !o.name.starts_with("broken_bonds."))
                    .enumerate()
                    .map(|(i, o)| format!("probe_{} = {} ({})", i + 1, o.name, o.unit))
                    .collect();
                let _ = writeln!(
                    h,
                    "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                    escape(name),
                    escape(s.description()),
                    s.duration(),
                    escape(&ins.join(", ")),
                    escape(&probes.join(", "))
                );
            }
            Err(e) => {
                let _ = writeln!(h, "<tr><td><code>{}</code></td><td colspan=4>{}</td></tr>", escape(name), escape(&e.to_string()));
            }
        }
    }
    let _ = writeln!(h, "</table>");
    package::documentation::<MaizeLab>(&rules, &h)
}

/// Write `<out_dir>/MaizeLab.fmu` from the cdylib at `so`: modelDescription.xml,
/// binaries/&lt;platform&gt;/MaizeLab.&lt;ext&gt;, documentation/index.html. Returns its path.
pub fn write_fmu(so: &Path, out_dir: &Path) -> Result<PathBuf, String> {
    package::write_fmu::<MaizeLab>(so, out_dir, &documentation(), &[])
}
