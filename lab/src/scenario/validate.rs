//! Consistency checks of a scenario beyond the TOML schema: names resolve, values are in range.

use std::collections::BTreeMap;

use super::Scenario;
use crate::error::{LabError, Result};

impl Scenario {
    /// Consistency checks beyond the TOML schema: names resolve, values are in range.
    pub(super) fn validate(&self) -> Result<()> {
        let f = &self.file;
        let bad = |m: String| Err(LabError::Invalid(m));
        if !(f.scenario.duration > 0.0 && f.scenario.duration.is_finite()) {
            return bad(format!("scenario.duration = {} must be > 0", f.scenario.duration));
        }
        if !(f.numerics.dt >= 0.0 && f.numerics.dt.is_finite()) {
            return bad(format!("numerics.dt = {} must be ≥ 0 (0 = automatic)", f.numerics.dt));
        }
        if !(f.numerics.dt_safety > 0.0 && f.numerics.dt_safety <= 1.0) {
            return bad(format!("numerics.dt_safety = {} must be in (0, 1]", f.numerics.dt_safety));
        }
        let mut names = BTreeMap::new();
        for m in &f.materials {
            if names.insert(m.name.as_str(), ()).is_some() {
                return bad(format!("material '{}' defined twice", m.name));
            }
        }
        let mat = |n: &str| -> Result<()> {
            if f.materials.iter().any(|m| m.name == n) {
                Ok(())
            } else {
                Err(LabError::Invalid(format!("unknown material '{n}'")))
            }
        };
        let class = |n: &str| -> Result<()> {
            if f.bond_classes.iter().any(|c| c.name == n) {
                Ok(())
            } else {
                Err(LabError::Invalid(format!("unknown bond class '{n}'")))
            }
        };
        for c in &f.bond_classes {
            if c.viscous_time != 0.0 && c.plastic.is_some() {
                return bad(format!("bond class '{}': viscous_time and plastic together: one law per class", c.name));
            }
            if !(c.viscous_time >= 0.0 && c.viscous_time.is_finite()) {
                return bad(format!("bond class '{}': viscous_time = {}: it must be finite and ≥ 0", c.name, c.viscous_time));
            }
        }
        for i in &f.interactions {
            mat(&i.materials[0])?;
            mat(&i.materials[1])?;
        }
        for s in &f.spheres {
            mat(&s.material)?;
        }
        for c in &f.chains {
            mat(&c.material)?;
            if let Some(b) = &c.bond_class {
                class(b)?;
            }
            if c.count == 0 {
                return bad(format!("chain '{}': count = 0: it must be ≥ 1", c.name));
            }
        }
        for c in &f.clumps {
            mat(&c.material)?;
        }
        for g in &f.geometry {
            mat(&g.material)?;
        }
        if let Some(form) = &f.bonds.form {
            for r in &form.rules {
                class(&r.class)?;
            }
        }
        for (_, _, c) in &f.bonds.explicit {
            class(c)?;
        }
        if let Some(t) = &f.scenario.tool {
            if !f.geometry.iter().any(|g| &g.name == t) {
                return bad(format!("scenario.tool '{t}' is not a geometry body"));
            }
        }
        for i in &f.inputs {
            if !matches!(i.component.as_str(), "x" | "y" | "z") {
                return bad(format!("input '{}': component must be x, y or z", i.name));
            }
            let ok = match (&i.geometry, &i.particle) {
                (Some(_), None) => matches!(i.quantity.as_str(), "velocity" | "angular_velocity"),
                (None, Some(_)) => matches!(i.quantity.as_str(), "force" | "torque" | "velocity"),
                _ => false,
            };
            if !ok {
                return bad(format!("input '{}': give a geometry (velocity, angular_velocity) or a particle (force, torque, velocity)", i.name));
            }
            if !i.start.is_finite() {
                return bad(format!("input '{}': start must be finite", i.name));
            }
        }
        // Names (materials, classes) are otherwise checked at build time against the world.
        Ok(())
    }
}
