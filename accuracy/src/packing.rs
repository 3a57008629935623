//! Random non-overlapping packings of equal spheres in a periodic cube, seeded: an FCC lattice
//! at the target solid fraction with random vacancies, melted by hard-sphere Monte Carlo moves.

/// splitmix64 (Steele, Lea, Flood 2014): small, seeded, reproducible.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    #[must_use]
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
}

/// A packing: sphere centres in [0, l)^3, periodic.
#[derive(Debug, Clone)]
pub struct Packing {
    pub l: f64,
    pub d: f64,
    pub centres: Vec<[f64; 3]>,
    /// Fraction of Monte Carlo moves accepted.
    pub acceptance: f64,
}

/// Periodic minimum-image squared distance.
fn dist2(a: &[f64; 3], b: &[f64; 3], l: f64) -> f64 {
    let mut s = 0.0;
    for k in 0..3 {
        let mut d = (a[k] - b[k]).abs();
        if d > 0.5 * l {
            d = l - d;
        }
        s += d * d;
    }
    s
}

/// Cell list over the periodic cube with cells of edge >= d.
struct Grid {
    m: usize,
    cell: f64,
    heads: Vec<Vec<usize>>,
}

impl Grid {
    fn new(l: f64, d: f64, centres: &[[f64; 3]]) -> Self {
        let m = ((l / d).floor() as usize).max(1);
        let mut g = Self {
            m,
            cell: l / m as f64,
            heads: vec![Vec::new(); m * m * m],
        };
        for (i, x) in centres.iter().enumerate() {
            let c = g.index(x);
            g.heads[c].push(i);
        }
        g
    }

    fn coords(&self, x: &[f64; 3]) -> [usize; 3] {
        [0, 1, 2].map(|a| ((x[a] / self.cell) as usize).min(self.m - 1))
    }

    fn index(&self, x: &[f64; 3]) -> usize {
        let [i, j, k] = self.coords(x);
        i + self.m * (j + self.m * k)
    }

    /// `true` if a sphere at x overlaps any other than `skip`.
    fn overlaps(&self, centres: &[[f64; 3]], x: &[f64; 3], skip: usize, d: f64, l: f64) -> bool {
        let d2 = d * d;
        let [ci, cj, ck] = self.coords(x);
        let m = self.m as isize;
        let span: &[isize] = if self.m >= 3 { &[-1, 0, 1] } else { &[0, 1] };
        for &dk in span {
            for &dj in span {
                for &di in span {
                    let w = |c: usize, o: isize| ((c as isize + o).rem_euclid(m)) as usize;
                    let b = w(ci, di) + self.m * (w(cj, dj) + self.m * w(ck, dk));
                    if self.heads[b]
                        .iter()
                        .any(|&j| j != skip && dist2(&centres[j], x, l) < d2)
                    {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Smallest centre distance over neighbouring grid cells (at most the grid cell edge).
    fn min_distance(&self, centres: &[[f64; 3]], l: f64) -> f64 {
        let mut best = self.cell * self.cell;
        let m = self.m as isize;
        for (i, x) in centres.iter().enumerate() {
            let [ci, cj, ck] = self.coords(x);
            for dk in -1..=1 {
                for dj in -1..=1 {
                    for di in -1..=1 {
                        let w = |c: usize, o: isize| ((c as isize + o).rem_euclid(m)) as usize;
                        let b = w(ci, di) + self.m * (w(cj, dj) + self.m * w(ck, dk));
                        for &j in &self.heads[b] {
                            if j > i {
                                best = best.min(dist2(&centres[j], x, l));
                            }
                        }
                    }
                }
            }
        }
        best.sqrt()
    }

    fn moved(&mut self, i: usize, from: usize, to: usize) {
        if from != to {
            let v = &mut self.heads[from];
            let p = v
                .iter()
                .position(|&j| j == i)
                .expect("particle in its cell");
            v.swap_remove(p);
            self.heads[to].push(i);
        }
    }
}

/// `n` spheres of diameter `d` in the periodic cube of edge `l`, `sweeps` Monte Carlo sweeps.
///
/// The start is an FCC lattice with random vacancies; where it does not fit (few spheres), it is
/// set up in a larger cube and compressed: Monte Carlo sweeps alternate with rescaling the cube
/// and the centres by as much as the closest pair allows, down to `l`.
///
/// # Panics
/// If the compression stalls (solid fraction far above 0.5).
#[must_use]
pub fn pack(l: f64, d: f64, n: usize, sweeps: usize, seed: u64) -> Packing {
    let mut rng = Rng::new(seed);
    // A (possibly rectangular) FCC lattice of kx x ky x kz cells with at least n sites whose
    // nearest neighbours do not overlap; the densest such start has the fewest vacancies.
    let mut k = 1;
    while 4 * k * k * k < n {
        k += 1;
    }
    let nearest = |ks: [usize; 3], box_l: f64| {
        let a = ks.map(|q| box_l / q as f64);
        let half = |x: f64, y: f64| 0.5 * (x * x + y * y).sqrt();
        a[0].min(a[1])
            .min(a[2])
            .min(half(a[0], a[1]))
            .min(half(a[0], a[2]))
            .min(half(a[1], a[2]))
    };
    let mut best: Option<[usize; 3]> = None;
    for kx in 1..=k + 1 {
        for ky in 1..=k + 1 {
            for kz in 1..=k + 1 {
                let sites = 4 * kx * ky * kz;
                if sites >= n
                    && nearest([kx, ky, kz], l) >= 1.0001 * d
                    && best.is_none_or(|b| sites < 4 * b[0] * b[1] * b[2])
                {
                    best = Some([kx, ky, kz]);
                }
            }
        }
    }
    // Otherwise a cubic lattice in a larger cube, compressed below.
    let ks = best.unwrap_or([k; 3]);
    let mut box_l = if best.is_some() {
        l
    } else {
        l.max(1.0001 * k as f64 * 2f64.sqrt() * d)
    };
    let a = ks.map(|q| box_l / q as f64);
    let basis = [
        [0.0, 0.0, 0.0],
        [0.5, 0.5, 0.0],
        [0.5, 0.0, 0.5],
        [0.0, 0.5, 0.5],
    ];
    let mut sites = Vec::with_capacity(4 * ks[0] * ks[1] * ks[2]);
    for z in 0..ks[2] {
        for y in 0..ks[1] {
            for x in 0..ks[0] {
                for b in &basis {
                    sites.push([
                        (x as f64 + b[0] + 0.25) * a[0],
                        (y as f64 + b[1] + 0.25) * a[1],
                        (z as f64 + b[2] + 0.25) * a[2],
                    ]);
                }
            }
        }
    }
    // Random vacancies: Fisher-Yates, keep the first n.
    for i in (1..sites.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        sites.swap(i, j);
    }
    sites.truncate(n);
    let mut centres = sites;
    let mut step = 0.1 * d;
    let (mut tried, mut accepted) = (0usize, 0usize);
    let mut sweep = |centres: &mut Vec<[f64; 3]>, box_l: f64, step: &mut f64, count: usize| {
        let mut grid = Grid::new(box_l, d, centres);
        for _ in 0..count {
            let mut acc_sweep = 0;
            for i in 0..n {
                let old = centres[i];
                let mut x = old;
                for c in &mut x {
                    *c = (*c + rng.range(-*step, *step)).rem_euclid(box_l);
                    if *c >= box_l {
                        *c = 0.0;
                    }
                }
                tried += 1;
                if !grid.overlaps(centres, &x, i, d, box_l) {
                    let (from, to) = (grid.index(&old), grid.index(&x));
                    centres[i] = x;
                    grid.moved(i, from, to);
                    accepted += 1;
                    acc_sweep += 1;
                }
            }
            // Aim at about 40 % acceptance.
            let rate = acc_sweep as f64 / n.max(1) as f64;
            *step = (*step * if rate > 0.4 { 1.2 } else { 0.8 }).clamp(1e-4 * d, 0.5 * box_l);
        }
        grid
    };
    let mut stalls = 0;
    while box_l > l {
        let grid = sweep(&mut centres, box_l, &mut step, 2);
        let closest = grid.min_distance(&centres, box_l);
        let f = (d / closest).max(l / box_l);
        if f > 1.0 - 1e-9 {
            stalls += 1;
            assert!(stalls < 10_000, "compression to {l} stalls at {box_l}");
            continue;
        }
        let old = box_l;
        box_l = if f * box_l <= l * (1.0 + 1e-12) {
            l
        } else {
            f * box_l
        };
        let scale = box_l / old;
        for x in &mut centres {
            for c in x.iter_mut() {
                *c = (*c * scale).min(box_l * (1.0 - 1e-15));
            }
        }
    }
    sweep(&mut centres, l, &mut step, sweeps);
    Packing {
        l,
        d,
        centres,
        acceptance: accepted as f64 / tried.max(1) as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packings_do_not_overlap_and_are_reproducible() {
        for phi in [0.1, 0.3, 0.5] {
            let (l, d) = (10.0, 1.0);
            let n = (phi * l * l * l / (std::f64::consts::PI / 6.0)).round() as usize;
            let p = pack(l, d, n, 20, 7);
            assert_eq!(p.centres.len(), n);
            for i in 0..n {
                for j in 0..i {
                    assert!(dist2(&p.centres[i], &p.centres[j], l) >= d * d * (1.0 - 1e-12));
                }
            }
            assert!(p.centres.iter().flatten().all(|&c| (0.0..l).contains(&c)));
            assert!(
                p.acceptance > 0.05,
                "phi {phi}: acceptance {}",
                p.acceptance
            );
            assert_eq!(pack(l, d, n, 20, 7).centres, p.centres);
        }
        // Few spheres: the FCC start does not fit and is compressed.
        let p = pack(6.67, 1.0, 283, 10, 3);
        for i in 0..283 {
            for j in 0..i {
                assert!(dist2(&p.centres[i], &p.centres[j], 6.67) >= 1.0 - 1e-9);
            }
        }
    }
}
