//! Deterministic helpers shared by the unit tests.

use crate::voidage::MeshTopology;

/// splitmix64 pseudo-random generator (Steele, Lea, Flood 2014): tiny, seeded, reproducible.
pub(crate) struct SplitMix64(u64);

impl SplitMix64 {
    pub(crate) fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform integer in [0, n).
    pub(crate) fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }

    pub(crate) fn vec3(&mut self, lo: f64, hi: f64) -> [f64; 3] {
        [self.range(lo, hi), self.range(lo, hi), self.range(lo, hi)]
    }
}

/// `|a - b| <= tol * max(|a|, |b|, floor)`.
pub(crate) fn rel_close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs()).max(f64::MIN_POSITIVE)
}

/// Owned Cartesian box of nx * ny * nz cubic cells of size h (zero-flux boundary).
#[derive(Clone)]
pub(crate) struct BoxMesh {
    pub owner: Vec<i32>,
    pub neighbour: Vec<i32>,
    pub coefficient: Vec<f64>,
    pub volumes: Vec<f64>,
    pub sizes: Vec<f64>,
    pub centres: Vec<[f64; 3]>,
    pub dims: [usize; 3],
}

impl BoxMesh {
    pub(crate) fn new(nx: usize, ny: usize, nz: usize, h: f64) -> Self {
        let id = |i: usize, j: usize, k: usize| (i + nx * (j + ny * k)) as i32;
        let mut m = Self {
            owner: Vec::new(),
            neighbour: Vec::new(),
            coefficient: Vec::new(),
            volumes: vec![h * h * h; nx * ny * nz],
            sizes: vec![h; nx * ny * nz],
            centres: Vec::new(),
            dims: [nx, ny, nz],
        };
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    m.centres.push([
                        (i as f64 + 0.5) * h,
                        (j as f64 + 0.5) * h,
                        (k as f64 + 0.5) * h,
                    ]);
                    for (di, dj, dk) in [(1, 0, 0), (0, 1, 0), (0, 0, 1)] {
                        if i + di < nx && j + dj < ny && k + dk < nz {
                            m.owner.push(id(i, j, k));
                            m.neighbour.push(id(i + di, j + dj, k + dk));
                            m.coefficient.push(h);
                        }
                    }
                }
            }
        }
        m
    }

    pub(crate) fn topology(&self) -> MeshTopology<'_> {
        MeshTopology::new(
            &self.owner,
            &self.neighbour,
            &self.coefficient,
            &self.volumes,
            &self.sizes,
        )
        .unwrap()
    }

    pub(crate) fn cell(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }
}
