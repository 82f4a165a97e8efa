//! Per-step diagnostics.

use crate::bond::MAX_BOND_CLASSES;

/// What the last step measured. Energies in J; counts of the step unless "total".
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diagnostics {
    /// Simulated time after the step (s).
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Kinetic energy at the start of the step (translation + rotation, with scaled masses).
    pub kinetic_energy: f64,
    /// Elastic strain energy in the intact bonds.
    pub bond_energy: f64,
    /// Elastic energy in the contacts (normal Hertz + tangential spring).
    pub contact_energy: f64,
    /// Energy dissipated since creation: contact damping and friction, rolling friction,
    /// bond damping, plastic work.
    pub dissipated_energy: f64,
    /// Strain energy released by bonds breaking, since creation.
    pub released_energy: f64,
    /// Particle–particle pairs in contact.
    pub contacts: u32,
    /// Particle–geometry contacts.
    pub geometry_contacts: u32,
    /// Candidate pairs in the Verlet list.
    pub contact_candidates: u32,
    /// Candidate particle–shape pairs.
    pub geometry_candidates: u32,
    /// Intact bonds.
    pub bonds_intact: u32,
    /// Bonds broken in this step.
    pub broken_this_step: u32,
    /// Bonds broken since creation, per bond class.
    pub broken_per_class: [u32; MAX_BOND_CLASSES],
    /// Bonds broken since creation, per mode (tension, compression, shear).
    pub broken_per_mode: [u32; 3],
    /// Verlet list rebuilds since creation (particle–particle, particle–geometry); the two
    /// lists are rebuilt together, so both count every rebuild.
    pub rebuilds: [u64; 2],
}

impl Default for Diagnostics {
    fn default() -> Self {
        Diagnostics {
            time: 0.0,
            step: 0,
            kinetic_energy: 0.0,
            bond_energy: 0.0,
            contact_energy: 0.0,
            dissipated_energy: 0.0,
            released_energy: 0.0,
            contacts: 0,
            geometry_contacts: 0,
            contact_candidates: 0,
            geometry_candidates: 0,
            bonds_intact: 0,
            broken_this_step: 0,
            broken_per_class: [0; MAX_BOND_CLASSES],
            broken_per_mode: [0; 3],
            rebuilds: [0; 2],
        }
    }
}

impl Diagnostics {
    /// Kinetic + bond + contact energy (J).
    pub fn mechanical_energy(&self) -> f64 {
        self.kinetic_energy + self.bond_energy + self.contact_energy
    }
    /// Bonds broken since creation (all classes).
    pub fn broken_total(&self) -> u32 {
        self.broken_per_mode.iter().sum()
    }
}
