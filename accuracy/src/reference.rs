//! The reference solid fraction: the exact sphere-cell overlap volume, by quadrature.

use crate::mesh::BoxMesh;
use crate::packing::Packing;

/// Solid fraction per cell of the periodic packing on the mesh covering its cube (spheres cut by
/// the cube faces wrap around, as the packing does).
///
/// Each sphere's bounding cube is sampled at the centres of a regular grid of spacing
/// min(d / 16, h / 8) (at least 16^3 points per sphere); the points inside the sphere are
/// counted per cell and the counts scaled so that the sphere deposits exactly its volume. The
/// error per cell is a few tenths of a percent of V_p for the shell of cut sample cells.
#[must_use]
pub fn exact_solid_fraction(mesh: &BoxMesh, packing: &Packing) -> Vec<f64> {
    let (h, n) = (mesh.h, mesh.n);
    assert!(
        (packing.l - n as f64 * h).abs() <= 1e-9 * packing.l,
        "the mesh must cover the packing's cube"
    );
    let d = packing.d;
    let r = 0.5 * d;
    let vp = std::f64::consts::PI / 6.0 * d * d * d;
    let m = ((d / (d / 16.0).min(h / 8.0)).ceil() as usize).max(16);
    let s = d / m as f64;
    let mut solid = vec![0.0; mesh.n_cells()];
    let mut counts: Vec<(usize, u32)> = Vec::new();
    let wrap = |v: f64| -> usize {
        let i = (v / h).floor() as isize;
        i.rem_euclid(n as isize) as usize
    };
    for x in &packing.centres {
        counts.clear();
        let mut total = 0u32;
        for c in 0..m {
            let pz = x[2] - r + (c as f64 + 0.5) * s;
            let dz = pz - x[2];
            for b in 0..m {
                let py = x[1] - r + (b as f64 + 0.5) * s;
                let dy = py - x[1];
                let rem = r * r - dz * dz - dy * dy;
                if rem <= 0.0 {
                    continue;
                }
                let half = rem.sqrt();
                let (jy, kz) = (wrap(py), wrap(pz));
                // Sample x positions inside the chord, grouped by cell.
                let a0 = ((x[0] - half - (x[0] - r)) / s - 0.5).ceil().max(0.0) as usize;
                let a1 =
                    (((x[0] + half - (x[0] - r)) / s - 0.5).floor() as isize).min(m as isize - 1);
                if a1 < a0 as isize {
                    continue;
                }
                for a in a0..=(a1 as usize) {
                    let px = x[0] - r + (a as f64 + 0.5) * s;
                    let cell = wrap(px) + n * (jy + n * kz);
                    match counts.last_mut() {
                        Some((last, k)) if *last == cell => *k += 1,
                        _ => counts.push((cell, 1)),
                    }
                    total += 1;
                }
            }
        }
        let share = vp / f64::from(total.max(1));
        for &(cell, k) in &counts {
            solid[cell] += f64::from(k) * share;
        }
    }
    let v = h * h * h;
    for s in &mut solid {
        *s /= v;
    }
    solid
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_sphere_in_a_cell_and_one_split_in_eight() {
        let mesh = BoxMesh::new(4, 1.0);
        let vp = std::f64::consts::PI / 6.0 * 0.5f64.powi(3);
        let inside = Packing {
            l: 4.0,
            d: 0.5,
            centres: vec![[1.5, 1.5, 1.5]],
            acceptance: 1.0,
        };
        let a = exact_solid_fraction(&mesh, &inside);
        assert!((a[mesh.cell_of([1.5, 1.5, 1.5])] - vp).abs() < 1e-12);
        let vertex = Packing {
            l: 4.0,
            d: 0.5,
            centres: vec![[2.0, 2.0, 2.0]],
            acceptance: 1.0,
        };
        let b = exact_solid_fraction(&mesh, &vertex);
        let total: f64 = b.iter().sum();
        assert!((total - vp).abs() < 1e-12);
        for c in b.iter().filter(|&&x| x > 0.0) {
            assert!((c - vp / 8.0).abs() < 1e-3 * vp);
        }
        // Wraps across the periodic faces.
        let corner = Packing {
            l: 4.0,
            d: 0.5,
            centres: vec![[0.0, 0.0, 0.0]],
            acceptance: 1.0,
        };
        let c = exact_solid_fraction(&mesh, &corner);
        assert_eq!(c.iter().filter(|&&x| x > 0.0).count(), 8);
    }
}
