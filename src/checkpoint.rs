//! Checkpoints: the complete engine state in one HDF5 file, so that a resumed run continues
//! bit for bit (particles with their forces, the box, the pair list with its springs and
//! build reference, the step counter). Written through a temporary file and a rename.

use crate::boundary::LeesEdwards;
use crate::contact::ContactLaw;
use crate::io::{self, h5err};
use crate::neighbours::PairList;
use crate::simulation::Simulation;
use crate::state::{Particles, Role};
use crate::{Error, Result};
use std::path::Path;

fn write_u32(g: &hdf5::Group, name: &str, v: &[u32]) -> Result<()> {
    g.new_dataset::<u32>().shape([v.len()]).create(name).and_then(|d| d.write(v)).map_err(h5err(name))
}

fn read_u32(g: &hdf5::Group, name: &str, file: &Path) -> Result<Vec<u32>> {
    g.dataset(name)
        .and_then(|d| d.read_raw::<u32>())
        .map_err(|e| Error::data(file.display(), format!("checkpoint dataset {name}: {e}")))
}

/// Store the engine state in group `g`.
pub fn write_simulation(g: &hdf5::Group, sim: &Simulation) -> Result<()> {
    let p = &sim.particles;
    write_u32(g, "id", &p.id)?;
    for (name, v) in [
        ("x", &p.x),
        ("y", &p.y),
        ("vx", &p.vx),
        ("vy", &p.vy),
        ("omega", &p.omega),
        ("radius", &p.radius),
        ("mass", &p.mass),
        ("inertia_factor", &p.inertia_factor),
        ("fx", &p.fx),
        ("fy", &p.fy),
        ("torque", &p.torque),
    ] {
        io::write_f64(g, name, v)?;
    }
    let roles: Vec<u32> = p.role.iter().map(|&r| r as u32).collect();
    write_u32(g, "role", &roles)?;
    let b = &sim.boundary;
    io::write_attr_f64(g, "lx", b.lx)?;
    io::write_attr_f64(g, "ly", b.ly)?;
    io::write_attr_f64(g, "offset", b.offset)?;
    io::write_attr_f64(g, "shear_rate", b.shear_rate)?;
    io::write_attr_u64(g, "periodic_y", b.periodic_y as u64)?;
    let l = &sim.law;
    for (name, v) in [("kn", l.kn), ("kt", l.kt), ("gamma_n", l.gamma_n), ("gamma_t", l.gamma_t), ("mu", l.mu), ("dt", sim.dt), ("time", sim.time)] {
        io::write_attr_f64(g, name, v)?;
    }
    io::write_attr_u64(g, "step", sim.step)?;
    io::write_attr_u64(g, "lammps_tilt_lag", sim.lammps_tilt_lag as u64)?;
    let list = &sim.list;
    write_u32(g, "pair_i", &list.i)?;
    write_u32(g, "pair_j", &list.j)?;
    io::write_f64(g, "pair_image_x", &list.image_x)?;
    io::write_f64(g, "pair_image_y", &list.image_y)?;
    let springs: Vec<f64> = list.spring.iter().flat_map(|s| [s[0], s[1]]).collect();
    io::write_f64(g, "pair_spring", &springs)?;
    io::write_f64(g, "list_x0", &list.x0)?;
    io::write_f64(g, "list_y0", &list.y0)?;
    io::write_attr_f64(g, "list_offset0", list.offset0)?;
    io::write_attr_f64(g, "list_skin", list.skin)?;
    io::write_attr_f64(g, "list_r_list", list.r_list)?;
    io::write_attr_u64(g, "list_builds", list.builds)?;
    io::write_attr_u64(g, "list_sort_particles", list.sort_particles as u64)
}

/// A checkpoint whose datasets do not fit together.
fn damaged(file: &Path, what: String) -> Error {
    Error::data(file.display(), format!("checkpoint {what}; the file is damaged or not written by fricjam: start the run again without --resume"))
}

fn attr_u64(g: &hdf5::Group, name: &str, file: &Path) -> Result<u64> {
    g.attr(name)
        .and_then(|a| a.read_scalar::<u64>())
        .map_err(|e| Error::data(file.display(), format!("checkpoint attribute {name}: {e}")))
}

/// Restore the engine state stored by [`write_simulation`].
pub fn read_simulation(g: &hdf5::Group, file: &Path) -> Result<Simulation> {
    let f = |name: &str| io::read_f64(g, name, file);
    let a = |name: &str| io::read_attr_f64(g, name, file);
    let roles = read_u32(g, "role", file)?
        .into_iter()
        .map(|r| match r {
            0 => Ok(Role::Bulk),
            1 => Ok(Role::WallFixed),
            2 => Ok(Role::WallMoving),
            _ => Err(Error::data(file.display(), format!("checkpoint role {r} is not 0, 1 or 2"))),
        })
        .collect::<Result<Vec<Role>>>()?;
    let particles = Particles {
        id: read_u32(g, "id", file)?,
        x: f("x")?,
        y: f("y")?,
        vx: f("vx")?,
        vy: f("vy")?,
        omega: f("omega")?,
        radius: f("radius")?,
        mass: f("mass")?,
        inertia_factor: f("inertia_factor")?,
        fx: f("fx")?,
        fy: f("fy")?,
        torque: f("torque")?,
        role: roles,
    };
    let n = particles.len();
    let p = &particles;
    let per_particle: [(&str, usize); 12] = [
        ("id", p.id.len()),
        ("y", p.y.len()),
        ("vx", p.vx.len()),
        ("vy", p.vy.len()),
        ("omega", p.omega.len()),
        ("radius", p.radius.len()),
        ("mass", p.mass.len()),
        ("inertia_factor", p.inertia_factor.len()),
        ("fx", p.fx.len()),
        ("fy", p.fy.len()),
        ("torque", p.torque.len()),
        ("role", p.role.len()),
    ];
    if let Some((name, len)) = per_particle.iter().find(|(_, len)| *len != n) {
        return Err(damaged(file, format!("dataset {name} has {len} entries but x has {n} (one per particle)")));
    }
    let boundary = LeesEdwards {
        lx: a("lx")?,
        ly: a("ly")?,
        offset: a("offset")?,
        shear_rate: a("shear_rate")?,
        periodic_y: attr_u64(g, "periodic_y", file)? != 0,
    };
    let law = ContactLaw { kn: a("kn")?, kt: a("kt")?, gamma_n: a("gamma_n")?, gamma_t: a("gamma_t")?, mu: a("mu")? };
    let springs = f("pair_spring")?;
    let mut list = PairList::new(a("list_skin")?);
    list.i = read_u32(g, "pair_i", file)?;
    list.j = read_u32(g, "pair_j", file)?;
    list.image_x = f("pair_image_x")?;
    list.image_y = f("pair_image_y")?;
    if springs.len() % 2 != 0 {
        return Err(damaged(file, format!("dataset pair_spring has {} values, not two per pair", springs.len())));
    }
    list.spring = springs.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
    list.x0 = f("list_x0")?;
    list.y0 = f("list_y0")?;
    list.offset0 = a("list_offset0")?;
    list.r_list = a("list_r_list")?;
    list.builds = attr_u64(g, "list_builds", file)?;
    list.sort_particles = attr_u64(g, "list_sort_particles", file)? != 0;
    let per_pair = [("pair_image_x", list.image_x.len()), ("pair_image_y", list.image_y.len())];
    if let Some((name, len)) = per_pair.iter().find(|(_, len)| *len != list.i.len()) {
        return Err(damaged(file, format!("dataset {name} has {len} entries but pair_i has {} (one per pair)", list.i.len())));
    }
    if list.x0.len() != list.y0.len() || !(list.x0.is_empty() || list.x0.len() == n) {
        return Err(damaged(file, format!("datasets list_x0 and list_y0 have {} and {} entries, not one per particle ({n})", list.x0.len(), list.y0.len())));
    }
    // the next build finds each pair's spring among the pairs of its smaller index ([`PairList::rebuild`])
    let listed_in_order = list.i.windows(2).all(|w| w[0] <= w[1]) && list.i.iter().zip(&list.j).all(|(a, c)| a < c);
    if list.j.len() != list.i.len() || list.spring.len() != list.i.len() || list.i.iter().chain(&list.j).any(|&k| k as usize >= n) || !listed_in_order {
        return Err(damaged(file, "pair list is inconsistent (pair_i, pair_j and pair_spring must have one entry per pair, indices below the particle count, sorted by i with i < j, as a list build writes them)".to_string()));
    }
    Ok(Simulation {
        particles,
        boundary,
        law,
        dt: a("dt")?,
        step: attr_u64(g, "step", file)?,
        time: a("time")?,
        list,
        pair_forces: Vec::new(),
        // validation-only timing (fricjam validate), never part of a production run
        lammps_tilt_lag: attr_u64(g, "lammps_tilt_lag", file)? != 0,
        execution: crate::forces::Execution::Parallel,
        tuning: crate::simulation::Tuning::default(),
    })
}

#[cfg(test)]
mod tests {
    use super::{read_simulation, write_simulation};
    use crate::simulation::Simulation;

    /// `sim` written to a new HDF5 file and read back.
    fn round_trip(sim: &Simulation, dir: &std::path::Path, name: &str) -> crate::Result<Simulation> {
        let path = dir.join(name);
        let file = hdf5::File::create(&path).unwrap();
        write_simulation(&file, sim)?;
        read_simulation(&file, &path)
    }

    #[test]
    fn a_pair_list_out_of_build_order_is_rejected() {
        let (p, b) = crate::prepare::random_packing(200, 0.8, 2).unwrap();
        let sim = Simulation::new(p, b, crate::contact::ContactLaw::default(), 0.05, 0.5).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let back = round_trip(&sim, dir.path(), "ok.h5").unwrap();
        assert_eq!((back.list.i.clone(), back.list.j.clone()), (sim.list.i.clone(), sim.list.j.clone()));
        // the same pairs in reverse order (each pair's arrays kept together), and one pair turned round
        let mut reversed = sim.clone();
        let l = &mut reversed.list;
        for v in [&mut l.i, &mut l.j] {
            v.reverse();
        }
        l.image_x.reverse();
        l.image_y.reverse();
        l.spring.reverse();
        let mut turned = sim.clone();
        let l = &mut turned.list;
        (l.i[0], l.j[0]) = (l.j[0], l.i[0]);
        for (bad, name) in [(reversed, "reversed.h5"), (turned, "turned.h5")] {
            let message = round_trip(&bad, dir.path(), name).err().map(|e| e.to_string()).unwrap_or_default();
            assert!(message.contains("sorted by i with i < j") && message.contains(name), "{name}: {message:?}");
        }
    }

    #[test]
    fn a_checkpoint_whose_arrays_do_not_fit_together_is_an_error() {
        let (p, b) = crate::prepare::random_packing(200, 0.8, 2).unwrap();
        let sim = Simulation::new(p, b, crate::contact::ContactLaw::default(), 0.05, 0.5).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let mut short_vy = sim.clone();
        short_vy.particles.vy.pop();
        let mut no_image = sim.clone();
        no_image.list.image_y.pop();
        for (bad, name, says) in [(short_vy, "vy.h5", "dataset vy has 199 entries but x has 200"), (no_image, "image.h5", "dataset pair_image_y has")] {
            let message = round_trip(&bad, dir.path(), name).err().map(|e| e.to_string()).unwrap_or_default();
            assert!(message.contains(says) && message.contains(name), "{name}: {message:?}");
        }
        // an odd number of spring values: written by hand, since a list cannot hold half a spring
        let path = dir.path().join("springs.h5");
        let file = hdf5::File::create(&path).unwrap();
        write_simulation(&file, &sim).unwrap();
        file.unlink("pair_spring").unwrap();
        let odd: Vec<f64> = vec![0.0; 2 * sim.list.i.len() - 1];
        crate::io::write_f64(&file, "pair_spring", &odd).unwrap();
        let message = read_simulation(&file, &path).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(message.contains("pair_spring has") && message.contains("not two per pair"), "{message:?}");
    }
}
