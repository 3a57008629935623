//! Uniform box mesh of n^3 cubic cells (zero-flux walls), with the face lists the diffusion
//! models take.

use coupling_core::voidage::{DiffusionMesh, MeshTopology, ProcessorFaces};
use coupling_core::Result;

/// n x n x n cubic cells of edge h, origin at 0; cell (i, j, k) has index i + n (j + n k).
#[derive(Debug, Clone)]
pub struct BoxMesh {
    /// Cells per side.
    pub n: usize,
    /// Cell edge, m.
    pub h: f64,
    pub owner: Vec<i32>,
    pub neighbour: Vec<i32>,
    pub coefficient: Vec<f64>,
    pub volumes: Vec<f64>,
    pub sizes: Vec<f64>,
    pub centres: Vec<[f64; 3]>,
}

impl BoxMesh {
    /// Builds the mesh; internal faces in OpenFOAM's order (by owner, then neighbour).
    #[must_use]
    pub fn new(n: usize, h: f64) -> Self {
        let id = |i: usize, j: usize, k: usize| i + n * (j + n * k);
        let cells = n * n * n;
        let mut m = Self {
            n,
            h,
            owner: Vec::with_capacity(3 * cells),
            neighbour: Vec::with_capacity(3 * cells),
            coefficient: Vec::with_capacity(3 * cells),
            volumes: vec![h * h * h; cells],
            sizes: vec![h; cells],
            centres: Vec::with_capacity(cells),
        };
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    m.centres.push([
                        (i as f64 + 0.5) * h,
                        (j as f64 + 0.5) * h,
                        (k as f64 + 0.5) * h,
                    ]);
                    let c = id(i, j, k) as i32;
                    // Upper neighbours in increasing index: +x, +y, +z.
                    for (di, dj, dk) in [(1, 0, 0), (0, 1, 0), (0, 0, 1)] {
                        if i + di < n && j + dj < n && k + dk < n {
                            m.owner.push(c);
                            m.neighbour.push(id(i + di, j + dj, k + dk) as i32);
                            m.coefficient.push(h); // |S_f| / |d_PN| = h^2 / h
                        }
                    }
                }
            }
        }
        m
    }

    /// Number of cells.
    #[must_use]
    pub fn n_cells(&self) -> usize {
        self.volumes.len()
    }

    /// Cell holding point x (clamped into the box).
    #[must_use]
    pub fn cell_of(&self, x: [f64; 3]) -> usize {
        let idx = |a: usize| ((x[a] / self.h).floor().max(0.0) as usize).min(self.n - 1);
        idx(0) + self.n * (idx(1) + self.n * idx(2))
    }

    /// Cell holding point x, or -1 outside the box.
    #[must_use]
    pub fn cell_or_none(&self, x: [f64; 3]) -> i32 {
        let l = self.n as f64 * self.h;
        if x.iter().all(|&c| (0.0..l).contains(&c)) {
            self.cell_of(x) as i32
        } else {
            -1
        }
    }

    /// `true` if cell c is at least `margin` (m) from every wall. A cell exactly `margin` away
    /// counts on both sides: the allowance of 1e-9 h absorbs the round-off of the centre
    /// arithmetic, which otherwise dropped such cells on the upper side only (voidageAccuracyFoam
    /// uses the same allowance, so both paths average over the same cells).
    #[must_use]
    pub fn interior(&self, c: usize, margin: f64) -> bool {
        let l = self.n as f64 * self.h;
        let x = self.centres[c];
        let m = margin - 1e-9 * self.h;
        x.iter()
            .all(|&v| v - 0.5 * self.h >= m && l - (v + 0.5 * self.h) >= m)
    }

    /// Internal-face view.
    ///
    /// # Errors
    /// Never for a mesh built by [`BoxMesh::new`].
    pub fn topology(&self) -> Result<MeshTopology<'_>> {
        MeshTopology::new(
            &self.owner,
            &self.neighbour,
            &self.coefficient,
            &self.volumes,
            &self.sizes,
        )
    }

    /// Owned, validated copy for the per-step calls.
    ///
    /// # Errors
    /// Never for a mesh built by [`BoxMesh::new`].
    pub fn diffusion_mesh(&self) -> Result<DiffusionMesh> {
        DiffusionMesh::new(&self.topology()?, &ProcessorFaces::default())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_counts_and_lookup() {
        let m = BoxMesh::new(4, 0.5);
        assert_eq!(m.n_cells(), 64);
        assert_eq!(m.owner.len(), 3 * 4 * 4 * 3);
        assert!(m.topology().is_ok());
        assert_eq!(m.cell_of([0.6, 0.1, 1.9]), 1 + 4 * 3 * 4);
        assert_eq!(m.cell_or_none([2.0, 0.1, 0.1]), -1);
        assert!(m.interior(m.cell_of([1.1, 1.1, 1.1]), 0.5));
        assert!(!m.interior(0, 0.1));
        // Exactly one margin away from both walls: interior on both sides alike.
        let b = BoxMesh::new(20, 1e-3);
        let interior =
            (0..20).filter(|&i| b.interior(b.cell_of([(i as f64 + 0.5) * 1e-3, 0.01, 0.01]), 2e-3));
        assert_eq!(interior.collect::<Vec<_>>(), (2..18).collect::<Vec<_>>());
    }
}
