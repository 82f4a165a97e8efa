//! The plant builder: the virtual maize stalk of the thesis (5.2.1, 5.2.2) from the data
//! files (data/plant.toml, data/parameters/*.toml), at a chosen particle resolution.
//!
//! * [`data`]: [`PlantData`] (Table 5.1 and the structure) and [`ParameterSet`]
//!   (`reference`, `calibrated-thesis`) answering materials, interactions and bond classes
//!   per internode as scenario definitions.
//! * [`stalk`]: [`Resolution`], the ring/core/node geometry, [`segment`] and
//!   [`internode_sample`] giving a [`StalkSegment`] (spheres, materials, interactions,
//!   bond classes, formation rules) to put into a [`ScenarioFile`](crate::scenario::ScenarioFile).
//! * [`ear`]: the [`Ear`] (Table 5.3) and the [`Shank`] (Table 5.2), and [`hang`], which
//!   grows the shank from an internode and hangs the ear at its measured position (5.2.1).

pub mod data;
pub mod ear;
mod pack;
pub mod stalk;

#[cfg(test)]
mod tests;

pub use data::{BondKind, Internode, Node, ParameterSet, PlantData, Section, PARAMETER_SETS};
pub use ear::{hang, Ear, HangingEar, Shank, ShankSite};
pub use pack::PackReport;
pub use stalk::{
    internode_geometry, internode_sample, internode_with_nodes, node_geometry, node_layer, skin_ring, segment, type_id, BondCensus, CoreGeometry, NodeBonds, InternodeGeometry, Layout, NodeGeometry, NodePlacement, Part,
    PartKind, Resolution, StalkSegment, COARSE_RING_A, COARSE_RING_B,
};
