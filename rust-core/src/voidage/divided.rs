//! `divided`: each particle's volume split over satellite points inside the sphere, each share
//! going to the cell that holds its point (the well-known CFDEM-style reference model; the point
//! layout here is this crate's own).

use super::bounding::bound_and_report;
use super::VoidageReport;
use crate::error::{check_len, check_open, CouplingError, Result};
use crate::mesh::check_positive;
use crate::particles::ParticleView;

/// Number of satellite points per particle.
pub const SATELLITES: usize = 29;

/// 6 axis and 8 diagonal unit directions.
const DIRECTIONS: [[f64; 3]; 14] = {
    const A: f64 = 0.577_350_269_189_625_8; // 1 / sqrt(3)
    [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [A, A, A],
        [A, A, -A],
        [A, -A, A],
        [A, -A, -A],
        [-A, A, A],
        [-A, A, -A],
        [-A, -A, A],
        [-A, -A, -A],
    ]
};

/// Satellite offsets in units of the particle radius.
///
/// The sphere is cut into 29 parts of equal volume: a central ball (1/29 of the volume, point at
/// the centre) and two shells of 14/29 each, between radii (1/29)^(1/3), (15/29)^(1/3) and 1.
/// Each shell holds 14 points (the 6 axis and 8 diagonal directions; the outer shell turned by
/// 45 degrees about z so that the two shells interleave) at the radius that halves the shell's
/// volume, (8/29)^(1/3) = 0.651 and (22/29)^(1/3) = 0.911. The point set has the sphere's centroid
/// and, to 1 %, its second moment (0.606 r^2 against 3/5 r^2), so the deposited field has the
/// particle's centre of mass and about its spread.
#[must_use]
pub fn satellite_offsets() -> [[f64; 3]; SATELLITES] {
    let inner = (8.0_f64 / 29.0).cbrt();
    let outer = (22.0_f64 / 29.0).cbrt();
    let (s, c) = std::f64::consts::FRAC_PI_4.sin_cos();
    let mut out = [[0.0; 3]; SATELLITES];
    for (k, d) in DIRECTIONS.iter().enumerate() {
        out[1 + k] = [inner * d[0], inner * d[1], inner * d[2]];
        let turned = [c * d[0] - s * d[1], s * d[0] + c * d[1], d[2]];
        out[15 + k] = [outer * turned[0], outer * turned[1], outer * turned[2]];
    }
    out
}

/// Divided voidage: V_p / 29 to the cell of each satellite point.
///
/// The caller locates the satellite points x_p + r_p o_k ([`satellite_offsets`]) in its mesh and
/// passes their cells (-1: not in this rank's mesh). A share whose point is in no rank's mesh
/// (a particle overlapping a wall, or a point the locator misses) goes to the particle's host
/// cell, so the located volume is conserved exactly. In parallel every rank passes all slots and
/// deposits the shares whose points are in its mesh; `found` then gives, per particle, the number
/// of its points located on any rank (a sum over the ranks), and the host rank adds the rest.
///
/// | Property | Description | Type | Required | Default |
/// |---|---|---|---|---|
/// | `alphaMin` | lower bound of alpha_f | scalar in (0, 1) | yes | - |
#[derive(Debug, Clone)]
pub struct DividedVoidage {
    alpha_min: f64,
    offsets: [[f64; 3]; SATELLITES],
}

impl DividedVoidage {
    /// # Errors
    /// [`CouplingError::OutOfRange`] (`alphaMin`) unless `0 < alpha_min < 1`.
    pub fn new(alpha_min: f64) -> Result<Self> {
        Ok(Self {
            alpha_min: check_open("alphaMin", alpha_min, 0.0, 1.0, "(0, 1)")?,
            offsets: satellite_offsets(),
        })
    }

    /// Lower bound of the fluid fraction.
    #[must_use]
    pub fn alpha_min(&self) -> f64 {
        self.alpha_min
    }

    /// Satellite offsets in radii.
    #[must_use]
    pub fn offsets(&self) -> &[[f64; 3]; SATELLITES] {
        &self.offsets
    }

    /// Writes the satellite points of particle `i` into `out`, m.
    pub fn satellites_of(&self, particles: &ParticleView, i: usize, out: &mut [[f64; 3]]) {
        let x = particles.positions[i];
        let r = particles.radii[i];
        for (o, k) in out.iter_mut().zip(&self.offsets) {
            *o = [x[0] + r * k[0], x[1] + r * k[1], x[2] + r * k[2]];
        }
    }

    /// Writes alpha_f of every cell into `fluid_fraction` and the host-cell fluid fraction of
    /// every particle into `particle_fluid_fraction` (1 off this rank).
    ///
    /// `satellite_cells` has 29 entries per particle (particle-major). `found` is empty (serial:
    /// the points with a cell here are all there are) or has one entry per particle: the number of
    /// its points located on any rank, or -1 if no rank hosts the particle. A particle without a
    /// host cell on any rank deposits nothing, as with [`crate::voidage::centre`]. The report's `particle_volume` is the volume of the
    /// particles hosted here; in parallel part of it may sit in other ranks' cells (the sums over
    /// the ranks match).
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`], [`CouplingError::InvalidCell`] (host or satellite
    /// cell outside the mesh), [`CouplingError::InvalidValue`] (`found` below the local count),
    /// [`CouplingError::NonFinite`] / [`CouplingError::InvalidValue`] for a cell volume that is
    /// not finite and `> 0`. Outputs are untouched on error.
    pub fn compute(
        &self,
        particles: &ParticleView,
        cell_volumes: &[f64],
        satellite_cells: &[i32],
        found: &[i32],
        fluid_fraction: &mut [f64],
        particle_fluid_fraction: &mut [f64],
    ) -> Result<VoidageReport> {
        particles.check_lengths()?;
        let n = particles.len();
        let n_cells = cell_volumes.len();
        check_positive("cell_volumes", cell_volumes)?;
        check_len("fluid_fraction", n_cells, fluid_fraction.len())?;
        check_len("particle_fluid_fraction", n, particle_fluid_fraction.len())?;
        check_len("satellite_cells", SATELLITES * n, satellite_cells.len())?;
        if !found.is_empty() {
            check_len("found", n, found.len())?;
        }
        for i in 0..n {
            particles.host_cell(i, n_cells)?;
        }
        if let Some(index) = satellite_cells
            .iter()
            .position(|&c| c < -1 || c >= 0 && c as usize >= n_cells)
        {
            return Err(CouplingError::InvalidCell {
                index: index / SATELLITES,
                cell: i64::from(satellite_cells[index]),
            });
        }
        let local_count = |i: usize| {
            satellite_cells[SATELLITES * i..SATELLITES * (i + 1)]
                .iter()
                .filter(|&&c| c >= 0)
                .count()
        };
        if let Some(index) = (0..found.len()).find(|&i| {
            found[i] < local_count(i) as i32 && !(found[i] == -1 && particles.cells[i] < 0)
        }) {
            return Err(CouplingError::InvalidValue {
                what: "found",
                index,
                value: f64::from(found[index]),
                valid: "[points located on this rank, inf), or -1 for a particle no rank hosts",
            });
        }

        fluid_fraction.fill(0.0);
        let mut particle_volume = 0.0;
        let mut located = 0;
        for i in 0..n {
            // A particle no rank hosts (its centre outside the mesh) is lost, as with the
            // other models: none of its points deposit volume.
            let hosted = if found.is_empty() {
                particles.cells[i] >= 0
            } else {
                found[i] >= 0
            };
            if particles.radii[i] <= 0.0 || !hosted {
                continue;
            }
            let share = particles.volume(i) / SATELLITES as f64;
            let mut here = 0;
            for &c in &satellite_cells[SATELLITES * i..SATELLITES * (i + 1)] {
                if c >= 0 {
                    fluid_fraction[c as usize] += share;
                    here += 1;
                }
            }
            if let Ok(Some(host)) = particles.host_cell(i, n_cells) {
                let total = if found.is_empty() {
                    here
                } else {
                    found[i] as usize
                };
                // The host cell takes the shares no rank found; a point on a processor face
                // found by both ranks makes this negative, and the host gives the extra share
                // back, so the particle's volume is deposited exactly once.
                fluid_fraction[host] += (SATELLITES as f64 - total as f64) * share;
                particle_volume += particles.volume(i);
                located += 1;
            }
        }
        for (s, v) in fluid_fraction.iter_mut().zip(cell_volumes) {
            *s /= v;
        }
        bound_and_report(
            particles,
            cell_volumes,
            self.alpha_min,
            (particle_volume, located),
            fluid_fraction,
            particle_fluid_fraction,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::BoxMesh;

    /// Cell of a point in a BoxMesh (-1 outside).
    fn locate(m: &BoxMesh, h: f64, x: [f64; 3]) -> i32 {
        let ijk = [0, 1, 2].map(|a| (x[a] / h).floor());
        if (0..3).all(|a| ijk[a] >= 0.0 && (ijk[a] as usize) < m.dims[a]) {
            m.cell(ijk[0] as usize, ijk[1] as usize, ijk[2] as usize) as i32
        } else {
            -1
        }
    }

    /// sum_c (1 - alpha_c) V_c, m^3.
    fn solid_volume(alpha: &[f64], volumes: &[f64]) -> f64 {
        alpha.iter().zip(volumes).map(|(a, v)| (1.0 - a) * v).sum()
    }

    /// Satellite cells of every particle of `view` (particle-major, -1 outside the box).
    fn locate_satellites(
        model: &DividedVoidage,
        view: &ParticleView,
        m: &BoxMesh,
        h: f64,
    ) -> Vec<i32> {
        let mut sat = vec![-1; SATELLITES * view.len()];
        let mut pts = [[0.0; 3]; SATELLITES];
        for i in 0..view.len() {
            model.satellites_of(view, i, &mut pts);
            for (k, p) in pts.iter().enumerate() {
                sat[SATELLITES * i + k] = locate(m, h, *p);
            }
        }
        sat
    }

    #[test]
    fn offsets_have_sphere_moments() {
        let o = satellite_offsets();
        let n = SATELLITES as f64;
        for a in 0..3 {
            let m1: f64 = o.iter().map(|x| x[a]).sum::<f64>() / n;
            assert!(m1.abs() < 1e-15);
        }
        let m2: f64 = o
            .iter()
            .map(|x| x.iter().map(|c| c * c).sum::<f64>())
            .sum::<f64>()
            / n;
        assert!((m2 - 0.6).abs() < 0.01, "second moment {m2}");
        assert!(o.iter().all(|x| x.iter().map(|c| c * c).sum::<f64>() < 1.0));
    }

    #[test]
    fn conserves_volume_and_spreads_a_coarse_particle() {
        let h = 0.01;
        let m = BoxMesh::new(6, 6, 6, h);
        let model = DividedVoidage::new(0.3).unwrap();
        // One particle of d = 2h near a cell vertex, one half outside the box (wall overlap).
        let pos = [[3.03 * h, 2.98 * h, 3.01 * h], [0.2 * h, 2.5 * h, 2.5 * h]];
        let radii = [h, 0.5 * h];
        let cells = [m.cell(3, 3, 3) as i32, m.cell(0, 2, 2) as i32];
        let view = ParticleView::new(&pos, &pos, &radii, &cells).unwrap();
        let sat = locate_satellites(&model, &view, &m, h);
        assert!(
            sat[SATELLITES..].contains(&-1),
            "test needs a point outside"
        );
        let mut alpha = vec![0.0; m.volumes.len()];
        let mut pa = [0.0; 2];
        let rep = model
            .compute(&view, &m.volumes, &sat, &[], &mut alpha, &mut pa)
            .unwrap();
        let solid = solid_volume(&alpha, &m.volumes);
        let vp: f64 = (0..2).map(|i| view.volume(i)).sum();
        assert!(((solid + rep.clipped_volume) - vp).abs() < 1e-12 * vp);
        // The first particle is spread over the 8 cells around the vertex, equally.
        let around: Vec<usize> = (2..4)
            .flat_map(|i| (2..4).flat_map(move |j| (2..4).map(move |k| (i, j, k))))
            .map(|(i, j, k)| m.cell(i, j, k))
            .collect();
        let s0 = 1.0 - alpha[around[0]];
        assert!(s0 > 0.0);
        // PCM would put 4.19 into one cell; the worst of the 8 cells here holds 9 of the 29 points.
        assert!(rep.max_solid_fraction < 0.32 * view.volume(0) / m.volumes[0]);
        assert_eq!(rep.located, 2);
        // `found` consistent with the local count gives the same; inconsistent is refused.
        let found: Vec<i32> = (0..2)
            .map(|i| {
                sat[SATELLITES * i..SATELLITES * (i + 1)]
                    .iter()
                    .filter(|&&c| c >= 0)
                    .count() as i32
            })
            .collect();
        let mut alpha2 = vec![0.0; m.volumes.len()];
        model
            .compute(&view, &m.volumes, &sat, &found, &mut alpha2, &mut pa)
            .unwrap();
        assert_eq!(alpha, alpha2);
        assert!(model
            .compute(&view, &m.volumes, &sat, &[0, 0], &mut alpha2, &mut pa)
            .is_err());
        assert!(model
            .compute(&view, &m.volumes, &sat[1..], &[], &mut alpha2, &mut pa)
            .is_err());
    }

    /// A particle whose centre is outside the mesh (lost) but whose sphere reaches into it
    /// deposits nothing, serially and with `found` = -1, so the field holds exactly the volume
    /// of the located particles (docs/robustness.md, finding 3).
    #[test]
    fn a_lost_particle_deposits_none_of_its_inside_points() {
        let h = 0.01;
        let m = BoxMesh::new(4, 4, 4, h);
        let model = DividedVoidage::new(0.3).unwrap();
        let pos = [[-0.3 * h, 2.0 * h, 2.0 * h], [2.5 * h, 2.5 * h, 2.5 * h]];
        let radii = [h, 0.4 * h];
        let cells = [-1, m.cell(2, 2, 2) as i32];
        let view = ParticleView::new(&pos, &pos, &radii, &cells).unwrap();
        let sat = locate_satellites(&model, &view, &m, h);
        assert!(
            sat[..SATELLITES].iter().any(|&c| c >= 0),
            "test needs inside points"
        );
        for found in [vec![], vec![-1, SATELLITES as i32]] {
            let mut alpha = vec![0.0; m.volumes.len()];
            let mut pa = [0.0; 2];
            let rep = model
                .compute(&view, &m.volumes, &sat, &found, &mut alpha, &mut pa)
                .unwrap();
            let solid = solid_volume(&alpha, &m.volumes);
            assert_eq!(rep.located, 1);
            assert!((rep.particle_volume - view.volume(1)).abs() <= 1e-15 * view.volume(1));
            assert!((solid + rep.clipped_volume - view.volume(1)).abs() < 1e-12 * view.volume(1));
        }
    }

    /// Split the box in two "ranks" along x: each deposits its own points, the host adds the rest;
    /// the sum equals the serial field.
    #[test]
    fn two_rank_split_matches_serial() {
        let h = 0.01;
        let m = BoxMesh::new(6, 4, 4, h);
        let model = DividedVoidage::new(0.3).unwrap();
        let pos = [[2.9 * h, 2.0 * h, 2.0 * h], [1.5 * h, 1.5 * h, 1.5 * h]];
        let radii = [0.9 * h, 0.4 * h];
        let cells = [m.cell(2, 2, 2) as i32, m.cell(1, 1, 1) as i32];
        let view = ParticleView::new(&pos, &pos, &radii, &cells).unwrap();
        let mut pts = [[0.0; 3]; SATELLITES];
        let mut sat = vec![-1; 2 * SATELLITES];
        for i in 0..2 {
            model.satellites_of(&view, i, &mut pts);
            for (k, p) in pts.iter().enumerate() {
                sat[SATELLITES * i + k] = locate(&m, h, *p);
            }
        }
        let mut serial = vec![0.0; m.volumes.len()];
        let mut pa = [0.0; 2];
        model
            .compute(&view, &m.volumes, &sat, &[], &mut serial, &mut pa)
            .unwrap();
        // Rank r owns the cells with i < 3 (r = 0) or i >= 3 (r = 1); cells keep global numbers.
        let rank_of = |c: i32| usize::from(c as usize % 6 >= 3);
        let found: Vec<i32> = (0..2).map(|_| SATELLITES as i32).collect();
        let mut sum = vec![0.0; m.volumes.len()];
        for r in 0..2 {
            let sat_r: Vec<i32> = sat
                .iter()
                .map(|&c| if rank_of(c) == r { c } else { -1 })
                .collect();
            let cells_r: Vec<i32> = cells
                .iter()
                .map(|&c| if rank_of(c) == r { c } else { -1 })
                .collect();
            let view_r = ParticleView::new(&pos, &pos, &radii, &cells_r).unwrap();
            let mut alpha = vec![0.0; m.volumes.len()];
            model
                .compute(&view_r, &m.volumes, &sat_r, &found, &mut alpha, &mut pa)
                .unwrap();
            for c in 0..alpha.len() {
                if rank_of(c as i32) == r {
                    sum[c] = alpha[c];
                }
            }
        }
        for c in 0..sum.len() {
            assert!((sum[c] - serial[c]).abs() < 1e-15, "cell {c}");
        }
    }
}
