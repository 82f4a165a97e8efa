//! Legacy-format VTK output (ParaView opens it): particles as points with radius,
//! velocity and type; bonds as lines with axial force, shear force, moment and status.

use std::io::{self, Write};

use crate::storage::Storage;
use crate::world::World;

/// Write the particles of `w` as VTK PolyData (vertices).
pub fn write_particles<S: Storage, W: Write>(w: &World<S>, out: &mut W) -> io::Result<()> {
    let ps = w.particles();
    writeln!(out, "# vtk DataFile Version 3.0\nmaizedem particles t={:e}\nASCII\nDATASET POLYDATA", w.time())?;
    writeln!(out, "POINTS {} double", ps.len())?;
    for p in ps {
        writeln!(out, "{:e} {:e} {:e}", p.position.x, p.position.y, p.position.z)?;
    }
    writeln!(out, "VERTICES {} {}", ps.len(), 2 * ps.len())?;
    for i in 0..ps.len() {
        writeln!(out, "1 {i}")?;
    }
    writeln!(out, "POINT_DATA {}", ps.len())?;
    writeln!(out, "SCALARS radius double 1\nLOOKUP_TABLE default")?;
    for p in ps {
        writeln!(out, "{:e}", p.radius)?;
    }
    writeln!(out, "SCALARS type int 1\nLOOKUP_TABLE default")?;
    for p in ps {
        writeln!(out, "{}", p.type_id)?;
    }
    writeln!(out, "VECTORS velocity double")?;
    for p in ps {
        writeln!(out, "{:e} {:e} {:e}", p.velocity.x, p.velocity.y, p.velocity.z)?;
    }
    writeln!(out, "VECTORS force double")?;
    for p in ps {
        writeln!(out, "{:e} {:e} {:e}", p.force.x, p.force.y, p.force.z)?;
    }
    Ok(())
}

/// Write the bonds of `w` as VTK PolyData (lines between particle centres).
pub fn write_bonds<S: Storage, W: Write>(w: &World<S>, out: &mut W) -> io::Result<()> {
    let ps = w.particles();
    let bs = w.bonds();
    writeln!(out, "# vtk DataFile Version 3.0\nmaizedem bonds t={:e}\nASCII\nDATASET POLYDATA", w.time())?;
    writeln!(out, "POINTS {} double", ps.len())?;
    for p in ps {
        writeln!(out, "{:e} {:e} {:e}", p.position.x, p.position.y, p.position.z)?;
    }
    writeln!(out, "LINES {} {}", bs.len(), 3 * bs.len())?;
    for b in bs {
        writeln!(out, "2 {} {}", b.a, b.b)?;
    }
    writeln!(out, "CELL_DATA {}", bs.len())?;
    writeln!(out, "SCALARS broken int 1\nLOOKUP_TABLE default")?;
    for b in bs {
        writeln!(out, "{}", u8::from(!b.is_intact()))?;
    }
    writeln!(out, "SCALARS class int 1\nLOOKUP_TABLE default")?;
    for b in bs {
        writeln!(out, "{}", b.class)?;
    }
    writeln!(out, "SCALARS axial_force double 1\nLOOKUP_TABLE default")?;
    for b in bs {
        writeln!(out, "{:e}", if b.is_intact() { b.load.axial() } else { 0.0 })?;
    }
    writeln!(out, "SCALARS shear_force double 1\nLOOKUP_TABLE default")?;
    for b in bs {
        writeln!(out, "{:e}", if b.is_intact() { b.load.shear() } else { 0.0 })?;
    }
    writeln!(out, "SCALARS tensile_stress double 1\nLOOKUP_TABLE default")?;
    for b in bs {
        writeln!(out, "{:e}", if b.is_intact() { b.stresses().tensile } else { 0.0 })?;
    }
    Ok(())
}

/// Write `<stem>_particles.vtk` and `<stem>_bonds.vtk`.
pub fn write_files<S: Storage>(w: &World<S>, stem: &std::path::Path) -> io::Result<()> {
    let with = |suffix: &str| {
        let mut s = std::ffi::OsString::from(stem.as_os_str());
        s.push(suffix);
        std::path::PathBuf::from(s)
    };
    let mut f = io::BufWriter::new(std::fs::File::create(with("_particles.vtk"))?);
    write_particles(w, &mut f)?;
    f.flush()?;
    let mut f = io::BufWriter::new(std::fs::File::create(with("_bonds.vtk"))?);
    write_bonds(w, &mut f)?;
    f.flush()
}
