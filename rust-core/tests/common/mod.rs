//! Helpers shared by the integration tests and the benchmarks (`benches/kernels.rs` includes this
//! file with `#[path]`): a structured box mesh with its face data, a particle cloud in it, and a
//! seeded pseudo-random generator. No proptest here, so the benches can use it too.
#![allow(dead_code)] // each test binary uses a different subset

use coupling_core::voidage::SATELLITES;
use coupling_core::{DividedVoidage, MeshTopology, MeshView, ParticleView};

/// splitmix64 (Steele, Lea, Flood 2014): tiny, seeded, reproducible.
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform integer in [0, n).
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }

    pub fn vec3(&mut self, lo: f64, hi: f64) -> [f64; 3] {
        [self.range(lo, hi), self.range(lo, hi), self.range(lo, hi)]
    }

    /// Fisher-Yates shuffle.
    pub fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            let j = self.below(i as u64 + 1) as usize;
            v.swap(i, j);
        }
    }
}

/// Owned structured box of `dims[0] * dims[1] * dims[2]` cells of size `h` (m, per axis), with
/// the internal faces an OpenFOAM mesh would list (owner < neighbour), zero-flux boundary.
///
/// Face coefficient |S_f| / |d_PN|: for an x-face (h_y h_z) / h_x, and so on. Cell size
/// h_c = V_c^(1/3), as the OpenFOAM side passes it.
#[derive(Debug, Clone)]
pub struct BoxMesh {
    pub dims: [usize; 3],
    pub h: [f64; 3],
    pub owner: Vec<i32>,
    pub neighbour: Vec<i32>,
    pub coefficient: Vec<f64>,
    pub volumes: Vec<f64>,
    pub sizes: Vec<f64>,
    pub centres: Vec<[f64; 3]>,
}

impl BoxMesh {
    pub fn new(dims: [usize; 3], h: [f64; 3]) -> Self {
        let [nx, ny, nz] = dims;
        let n = nx * ny * nz;
        let id = |i: usize, j: usize, k: usize| (i + nx * (j + ny * k)) as i32;
        let volume = h[0] * h[1] * h[2];
        let coef = [h[1] * h[2] / h[0], h[0] * h[2] / h[1], h[0] * h[1] / h[2]];
        let mut m = Self {
            dims,
            h,
            owner: Vec::with_capacity(3 * n),
            neighbour: Vec::with_capacity(3 * n),
            coefficient: Vec::with_capacity(3 * n),
            volumes: vec![volume; n],
            sizes: vec![volume.cbrt(); n],
            centres: Vec::with_capacity(n),
        };
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    m.centres.push([
                        (i as f64 + 0.5) * h[0],
                        (j as f64 + 0.5) * h[1],
                        (k as f64 + 0.5) * h[2],
                    ]);
                    for (axis, (di, dj, dk)) in [(1, 0, 0), (0, 1, 0), (0, 0, 1)].iter().enumerate()
                    {
                        if i + di < nx && j + dj < ny && k + dk < nz {
                            m.owner.push(id(i, j, k));
                            m.neighbour.push(id(i + di, j + dj, k + dk));
                            m.coefficient.push(coef[axis]);
                        }
                    }
                }
            }
        }
        m
    }

    /// Cubic cells of edge `h`, about `n` cells in a box close to a cube.
    pub fn cubic(dims: [usize; 3], h: f64) -> Self {
        Self::new(dims, [h; 3])
    }

    pub fn n_cells(&self) -> usize {
        self.volumes.len()
    }

    pub fn n_faces(&self) -> usize {
        self.owner.len()
    }

    /// Box extent, m.
    pub fn extent(&self) -> [f64; 3] {
        [0, 1, 2].map(|a| self.dims[a] as f64 * self.h[a])
    }

    pub fn cell(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    /// Host cell of a point inside the box (clamped onto the last layer at the upper faces).
    pub fn locate(&self, x: [f64; 3]) -> i32 {
        let ijk =
            [0, 1, 2].map(|a| ((x[a] / self.h[a]).floor().max(0.0) as usize).min(self.dims[a] - 1));
        self.cell(ijk[0], ijk[1], ijk[2]) as i32
    }

    /// Host cell of a point, -1 outside the box.
    pub fn locate_inside(&self, x: [f64; 3]) -> i32 {
        let ext = self.extent();
        if (0..3).all(|a| x[a] >= 0.0 && x[a] < ext[a]) {
            self.locate(x)
        } else {
            -1
        }
    }

    pub fn topology(&self) -> MeshTopology<'_> {
        MeshTopology::new(
            &self.owner,
            &self.neighbour,
            &self.coefficient,
            &self.volumes,
            &self.sizes,
        )
        .expect("box mesh topology is valid")
    }

    pub fn view(&self) -> MeshView<'_> {
        MeshView::new(&self.centres, &self.volumes).expect("box mesh view is valid")
    }

    /// Smallest cell edge, m.
    pub fn h_min(&self) -> f64 {
        self.h[0].min(self.h[1]).min(self.h[2])
    }
}

/// Owned structure-of-arrays particle data.
#[derive(Debug, Clone, Default)]
pub struct Cloud {
    pub positions: Vec<[f64; 3]>,
    pub velocities: Vec<[f64; 3]>,
    pub radii: Vec<f64>,
    pub cells: Vec<i32>,
}

impl Cloud {
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    pub fn push(&mut self, x: [f64; 3], v: [f64; 3], r: f64, cell: i32) {
        self.positions.push(x);
        self.velocities.push(v);
        self.radii.push(r);
        self.cells.push(cell);
    }

    pub fn view(&self) -> ParticleView<'_> {
        ParticleView::new(&self.positions, &self.velocities, &self.radii, &self.cells)
            .expect("cloud is valid")
    }

    /// New cloud with particle `perm[i]` of `self` at index `i`.
    pub fn permuted(&self, perm: &[usize]) -> Self {
        Self {
            positions: perm.iter().map(|&p| self.positions[p]).collect(),
            velocities: perm.iter().map(|&p| self.velocities[p]).collect(),
            radii: perm.iter().map(|&p| self.radii[p]).collect(),
            cells: perm.iter().map(|&p| self.cells[p]).collect(),
        }
    }

    /// The same particles ordered by host cell (a stable sort: equal cells keep their order).
    pub fn sorted_by_cell(&self) -> Self {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by_key(|&i| self.cells[i]);
        self.permuted(&order)
    }
}

/// The positions of `cloud` over `frames` coupling steps: each particle moves `step` (m) a step
/// along a random direction of its own, out for half the frames and back for the other half,
/// kept inside the box (a cycle of frames has no jump); host cells located, the rest as in
/// `cloud`.
pub fn moving_frames(
    mesh: &BoxMesh,
    cloud: &Cloud,
    step: f64,
    frames: usize,
    rng: &mut SplitMix64,
) -> Vec<Cloud> {
    let ext = mesh.extent();
    let directions: Vec<[f64; 3]> = (0..cloud.len())
        .map(|_| loop {
            let v = rng.vec3(-1.0, 1.0);
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if n > 0.1 && n <= 1.0 {
                break v.map(|c| c / n);
            }
        })
        .collect();
    (0..frames)
        .map(|t| {
            let out = t.min(frames - t) as f64 * step;
            let mut frame = cloud.clone();
            for ((x, d), cell) in frame
                .positions
                .iter_mut()
                .zip(&directions)
                .zip(&mut frame.cells)
            {
                for a in 0..3 {
                    x[a] = (x[a] + out * d[a]).clamp(0.0, ext[a] * (1.0 - 1e-12));
                }
                *cell = mesh.locate(*x);
            }
            frame
        })
        .collect()
}

/// Random cloud of `n` particles uniformly in the box, velocities in [-1, 1] m/s; particle `i` is
/// coarse (d / h = `coarse_ratio`) if `i % coarse_every == 0`, else fine (d / h = `fine_ratio`),
/// h the smallest cell edge. All located.
pub fn random_cloud(
    mesh: &BoxMesh,
    n: usize,
    fine_ratio: f64,
    coarse_ratio: f64,
    coarse_every: usize,
    rng: &mut SplitMix64,
) -> Cloud {
    let ext = mesh.extent();
    let h = mesh.h_min();
    let mut cloud = Cloud::default();
    cloud.positions.reserve(n);
    cloud.velocities.reserve(n);
    cloud.radii.reserve(n);
    cloud.cells.reserve(n);
    for i in 0..n {
        let x = [0, 1, 2].map(|a| rng.range(0.0, ext[a]));
        let ratio = if coarse_every > 0 && i % coarse_every == 0 {
            coarse_ratio
        } else {
            fine_ratio
        };
        let cell = mesh.locate(x);
        cloud.push(x, rng.vec3(-1.0, 1.0), 0.5 * ratio * h, cell);
    }
    cloud
}

/// Cells of the `divided` satellite points, particle-major, as a serial caller locates them:
/// -1 for points outside the box and for every point of a particle not on this rank.
pub fn satellite_cells(model: &DividedVoidage, mesh: &BoxMesh, cloud: &Cloud) -> Vec<i32> {
    let view = cloud.view();
    let mut points = [[0.0; 3]; SATELLITES];
    let mut cells = Vec::with_capacity(SATELLITES * cloud.len());
    for i in 0..cloud.len() {
        if cloud.cells[i] < 0 {
            cells.extend([-1; SATELLITES]);
        } else {
            model.satellites_of(&view, i, &mut points);
            cells.extend(points.iter().map(|&x| mesh.locate_inside(x)));
        }
    }
    cells
}

/// `sum_c (1 - alpha_c) V_c`, m^3.
pub fn solid_in_cells(alpha: &[f64], volumes: &[f64]) -> f64 {
    alpha.iter().zip(volumes).map(|(a, v)| (1.0 - a) * v).sum()
}
