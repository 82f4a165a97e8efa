//! `MaizeHeaderRow.fmu`: documentation/index.html (the model's rules) and the archive, written
//! by the shared [`maizedem_fmi2::package`] (limits.toml goes along as `resources/limits.toml`).

use std::path::{Path, PathBuf};

use maizedem_fmi2::package;

use crate::model::{MaizeHeaderRow, DEFAULT_MAX_SUBSTEPS, LIMITS};

/// Library name of the MaizeHeaderRow cdylib (crate maizedem-fmu-header-row-cdylib).
pub const LIB_NAME: &str = "maizedem_fmu_header_row_cdylib";

const RULES: &str = r#"
<h2>Model</h2>
<p>The header row unit of maizedem (experiment <code>RU</code>, thesis 5.5 and chapter 8; docs/row_unit.md): one maize
plant (stalk N-1 to N-11, shank, ear) standing with its stump in a cylindrical&ndash;conical support (8.77 N down on each
support particle, gravity) and one row unit &mdash; row divider, two counter-rotating stalk rollers with knives, deck
plates with the 25 mm slot, the chopping blade, gathering chains &mdash; moving as rigid bodies at the machine's speeds.
<code>options</code> are the experiment's options (e.g. <code>stalk=rigid</code>: the stalk fixed, only shank and ear
move, the cheap variant; the default flexible plant costs about 0.2 s of wall time per sub-step).</p>
<h2>Initialisation</h2>
<p>The row unit is built at fmi2EnterInitializationMode. With <code>settle</code> = true (default),
fmi2ExitInitializationMode settles the plant with the unit standing until the ear's speed has stayed below 1e-3 m/s for
20 ms (5.5); if it does not within 1 s of engine time, fmi2Error with the reason. Settling advances the engine clock
(<code>engine_time</code>, <code>settled_time</code>), not the FMU time. Take the settled plant as an FMU state
(fmi2GetFMUstate / fmi2SerializeFMUstate) to start later runs from it without settling again.</p>
<h2>Inputs</h2>
<p>The four speeds may change at every communication step and are held over it. |value| above the stated limit
(<code>resources/limits.toml</code>) is refused with fmi2Error naming the input (the value is not applied); negative
values within it are allowed (reversing). NaN and infinite values are refused (fmi2Error).</p>
<h2>Communication steps</h2>
<p>A step h is taken as n = ceil(h/dt_used &minus; 1e-9) equal engine sub-steps. More than <code>max_substeps</code>
(default MAX_SUBSTEPS) sub-steps: fmi2Discard, nothing computed. The outputs are computed once per communication step
(<code>cut_pieces</code> walks the bond graph, which allocates). The state machine, logging and FMU-state rules are those
of the shared maizedem fmi2 layer (see MaizeLab's documentation).</p>
"#;

/// Write `<out_dir>/MaizeHeaderRow.fmu` from the cdylib at `so`. Returns its path.
pub fn write_fmu(so: &Path, out_dir: &Path) -> Result<PathBuf, String> {
    let rules = RULES.replace("MAX_SUBSTEPS", &DEFAULT_MAX_SUBSTEPS.to_string());
    let doc = package::documentation::<MaizeHeaderRow>(&rules, "");
    package::write_fmu::<MaizeHeaderRow>(so, out_dir, &doc, &[("resources/limits.toml".to_string(), LIMITS.as_bytes().to_vec())])
}
