//! Random (amorphous) non-overlapping packings of equal spheres in a periodic cube, seeded:
//! random sequential addition of smaller spheres, compressed to the target diameter by
//! hard-sphere Monte Carlo with growing spheres (see [`pack`]), and [`lattice_order`], the
//! measure that tells a random packing from a crystal.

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

/// Cell list over the periodic cube with cells of edge >= the largest diameter searched for.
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

    /// The distinct cells within one cell of x's (periodic), as a fixed array and its length:
    /// with fewer than 3 cells per side the offsets -1 and +1 would name the same cell twice,
    /// and a count would see pairs twice.
    fn neighbour_cells(&self, x: &[f64; 3]) -> ([usize; 27], usize) {
        let [ci, cj, ck] = self.coords(x);
        let m = self.m as isize;
        let span: &[isize] = match self.m {
            1 => &[0],
            2 => &[0, 1],
            _ => &[-1, 0, 1],
        };
        let w = |c: usize, o: isize| ((c as isize + o).rem_euclid(m)) as usize;
        let (mut cells, mut len) = ([0; 27], 0);
        for &dk in span {
            for &dj in span {
                for &di in span {
                    cells[len] = w(ci, di) + self.m * (w(cj, dj) + self.m * w(ck, dk));
                    len += 1;
                }
            }
        }
        (cells, len)
    }

    /// Whether a sphere other than `skip` is closer to x than sqrt(`d2`).
    fn any_within(&self, centres: &[[f64; 3]], x: &[f64; 3], skip: usize, d2: f64, l: f64) -> bool {
        self.count_unless_hard(centres, x, skip, d2, d2, l)
            .is_none()
    }

    /// The number of spheres other than `skip` closer to x than sqrt(`soft2`), or None as soon
    /// as one is closer than sqrt(`hard2`) (<= soft2). One pass with plain loops: this is the
    /// inner loop of the Monte Carlo.
    fn count_unless_hard(
        &self,
        centres: &[[f64; 3]],
        x: &[f64; 3],
        skip: usize,
        hard2: f64,
        soft2: f64,
        l: f64,
    ) -> Option<usize> {
        let mut count = 0;
        let (cells, len) = self.neighbour_cells(x);
        for &b in &cells[..len] {
            for &j in &self.heads[b] {
                if j != skip {
                    let r2 = dist2(&centres[j], x, l);
                    if r2 < hard2 {
                        return None;
                    }
                    count += usize::from(r2 < soft2);
                }
            }
        }
        Some(count)
    }

    /// Smallest squared centre distance over neighbouring grid cells (at most the squared grid
    /// cell edge), and the spheres with a neighbour closer than sqrt(`soft2`).
    fn scan(&self, centres: &[[f64; 3]], l: f64, soft2: f64) -> (f64, Vec<usize>) {
        let mut best = self.cell * self.cell;
        let mut close = vec![false; centres.len()];
        for (i, x) in centres.iter().enumerate() {
            let (cells, len) = self.neighbour_cells(x);
            for &b in &cells[..len] {
                for &j in &self.heads[b] {
                    if j > i {
                        let r2 = dist2(&centres[j], x, l);
                        best = best.min(r2);
                        if r2 < soft2 {
                            (close[i], close[j]) = (true, true);
                        }
                    }
                }
            }
        }
        (best, (0..centres.len()).filter(|&i| close[i]).collect())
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

/// Why [`pack`] could not make a packing.
#[derive(Debug, Clone, PartialEq)]
pub enum PackingError {
    /// Box edge, diameter or count out of range (message says which).
    Input(String),
    /// Random sequential addition found no free place for sphere `placed` after many tries.
    Insertion { placed: usize, n: usize },
    /// The compression stopped growing the diameter (m) short of the target (m).
    Stalled { diameter: f64, target: f64 },
}

impl std::fmt::Display for PackingError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Input(m) => write!(f, "packing: {m}"),
            Self::Insertion { placed, n } => write!(
                f,
                "packing: random sequential addition found no place for sphere {placed} of {n}"
            ),
            Self::Stalled { diameter, target } => write!(
                f,
                "packing: the compression stalls at diameter {diameter:e} m (target {target:e} m)"
            ),
        }
    }
}

impl std::error::Error for PackingError {}

/// Solid fraction of the random sequential addition start. Below the RSA jamming limit
/// (0.38), so that a random trial position is free often enough (a few % of tries at the
/// end); higher, so that the slower compression has less to do.
const START_FRACTION: f64 = 0.3;
/// Highest solid fraction accepted: random packings of equal spheres jam near 0.64, and the
/// compression slows down long before that.
const MAX_FRACTION: f64 = 0.58;
/// Tries of random sequential addition per sphere before giving up.
const INSERTION_TRIES: usize = 100_000;
/// Monte Carlo sweeps the compression may take in total before it counts as stalled.
const MAX_COMPRESSION_SWEEPS: usize = 20_000;

/// `n` equal spheres of diameter `d` (m) in the periodic cube of edge `l` (m), amorphous and
/// exactly non-overlapping (every minimum-image centre distance >= d in floating point),
/// followed by `sweeps` hard-sphere Monte Carlo sweeps at the target; deterministic for `seed`.
///
/// 1. Random sequential addition of n spheres of the smaller diameter d0 with solid fraction
///    min(target, 0.3) (uniform random trial positions, overlapping ones rejected).
/// 2. Compression: hard-sphere Monte Carlo moves, each keeping every distance >= the current
///    diameter d_c and not increasing the moved sphere's number of neighbours closer than the
///    next diameter d_n = d_c (1 + g); so the number of pairs closer than d_n never grows.
///    After each sweep the spheres still closer than d_n to another get up to 30 extra moves
///    (the last few pairs would otherwise take many sweeps), then d_c becomes the smallest
///    pair distance (capped at d). Once no pair is closer than d_n, d_n moves on (g grows from
///    2 % to at most 5 % while steps take few sweeps, halves if a step is caged), until d_c = d:
///    about 50 sweeps to 0.5 for 10^3 spheres, a few hundred for 10^5 (a cage
///    somewhere becomes likelier with more spheres).
///
/// Why not the former FCC start melted by Monte Carlo: at solid fraction 0.5 hard spheres are
/// in the fluid-crystal coexistence range, and the lattice never melted (lattice order 0.7-1).
/// Growing from a dilute random start does not go through a crystal at all, and the compression
/// is fast (tens of sweeps) against the very slow crystal nucleation of hard spheres below
/// about 0.55, so the result is a (metastable) fluid. Why not growing to the smallest pair
/// distance alone (no d_n): among N spheres the closest pair is about d / (36 N) from contact
/// at 0.5, which stalls for large N. Why not Lubachevsky-Stillinger event-driven growth: it
/// does the same job with far more code (event queue, collision prediction with growing radii).
///
/// # Errors
/// [`PackingError::Input`] if `l`, `d` are not positive and finite, `d` >= l / 2 or the solid
/// fraction exceeds 0.58; [`PackingError::Insertion`] / [`PackingError::Stalled`] if a stage
/// does not finish (not seen below 0.58).
pub fn pack(l: f64, d: f64, n: usize, sweeps: usize, seed: u64) -> Result<Packing, PackingError> {
    let vp = std::f64::consts::PI / 6.0 * d * d * d;
    let phi = n as f64 * vp / (l * l * l);
    if !(l.is_finite() && d.is_finite() && l > 0.0 && d > 0.0) {
        return Err(PackingError::Input(format!(
            "box edge {l} and diameter {d} must be > 0"
        )));
    }
    if 2.0 * d >= l {
        return Err(PackingError::Input(format!(
            "diameter {d} must be below half the box edge {l} (minimum image)"
        )));
    }
    if phi > MAX_FRACTION {
        return Err(PackingError::Input(format!(
            "solid fraction {phi} above {MAX_FRACTION}"
        )));
    }
    let mut rng = Rng::new(seed);
    let d0 = d * (START_FRACTION / phi).min(1.0).cbrt();

    // 1. Random sequential addition at d0; the grid's cells fit the target d (searched later).
    let mut centres: Vec<[f64; 3]> = Vec::with_capacity(n);
    let mut grid = Grid::new(l, d, &centres);
    for placed in 0..n {
        let mut tries = 0;
        let x = loop {
            let x = [0, 1, 2].map(|_| rng.range(0.0, l));
            if !grid.any_within(&centres, &x, usize::MAX, d0 * d0, l) {
                break x;
            }
            tries += 1;
            if tries >= INSERTION_TRIES {
                return Err(PackingError::Insertion { placed, n });
            }
        };
        let c = grid.index(&x);
        grid.heads[c].push(placed);
        centres.push(x);
    }

    // 2. Compression from d0 to d, then 3. equilibration at d.
    let mut mc = Mc {
        step: 0.1 * d,
        tried: 0,
        accepted: 0,
    };
    let (mut dc, mut growth) = (d0, 0.02);
    let mut dn = d.min(dc * (1.0 + growth));
    let (mut total, mut this_step) = (0, 0);
    let mut close = Vec::new();
    while dc < d {
        mc.sweep(&mut rng, &mut centres, &mut grid, l, dc, dn);
        // The close spheres of the last scan: while d_n stays, the sweep only removes some.
        mc.clear_close_pairs(&mut rng, &mut centres, &mut grid, &close, l, dc, dn);
        total += 1;
        this_step += 1;
        if total > MAX_COMPRESSION_SWEEPS {
            return Err(PackingError::Stalled {
                diameter: dc,
                target: d,
            });
        }
        // Every move kept all distances >= dc, so the smallest distance only grows.
        let closest2;
        (closest2, close) = grid.scan(&centres, l, dn * dn);
        if closest2 >= d * d {
            dc = d;
        } else if closest2 >= dc * dc {
            dc = closest2.sqrt().min(d);
        }
        if closest2 >= dn * dn {
            // The sweeps a step takes grow only as the log of its number of close pairs (each
            // sweep clears most), i.e. of g: grow g while a step takes few sweeps; only a cage
            // (below) makes it smaller.
            if this_step <= 6 {
                growth = (1.2 * growth).min(0.05);
            }
            dn = d.min(dc * (1.0 + growth));
            this_step = 0;
        } else if this_step > 20 {
            // Caged: a smaller next diameter is easier to clear.
            growth = (0.5 * growth).max(1e-4);
            dn = d.min(dc * (1.0 + growth)).max(dc);
            this_step = 0;
        }
    }
    for _ in 0..sweeps {
        mc.sweep(&mut rng, &mut centres, &mut grid, l, d, d);
    }
    Ok(Packing {
        l,
        d,
        centres,
        acceptance: mc.accepted as f64 / mc.tried.max(1) as f64,
    })
}

/// Hard-sphere Monte Carlo state: the trial step (m) and the move counts.
struct Mc {
    step: f64,
    tried: usize,
    accepted: usize,
}

impl Mc {
    /// One sweep of random displacements (each sphere once, in index order): a move is
    /// accepted if it leaves no centre closer than `hard` (m) and the moved sphere no more
    /// neighbours closer than `soft` (m, >= hard) than before.
    fn sweep(
        &mut self,
        rng: &mut Rng,
        centres: &mut [[f64; 3]],
        grid: &mut Grid,
        l: f64,
        hard: f64,
        soft: f64,
    ) {
        let n = centres.len();
        let mut accepted = 0;
        for i in 0..n {
            accepted += usize::from(self.try_move(rng, centres, grid, i, l, hard, soft));
        }
        self.accepted += accepted;
        // Aim at about 40 % acceptance.
        let rate = accepted as f64 / n.max(1) as f64;
        self.step = (self.step * if rate > 0.4 { 1.2 } else { 0.8 }).clamp(1e-5 * hard, 0.25 * l);
    }

    /// One random displacement of sphere `i` (uniform in the cube of half-edge `step`), see
    /// [`Mc::accept`]; returns whether it was accepted.
    #[allow(clippy::too_many_arguments)]
    fn try_move(
        &mut self,
        rng: &mut Rng,
        centres: &mut [[f64; 3]],
        grid: &mut Grid,
        i: usize,
        l: f64,
        hard: f64,
        soft: f64,
    ) -> bool {
        let shift = [0, 1, 2].map(|_| rng.range(-self.step, self.step));
        self.accept(centres, grid, i, shift, l, hard, soft)
    }

    /// Moves sphere `i` by `shift` (m, periodic) if that leaves no centre closer than `hard`
    /// (m) and the sphere no more neighbours closer than `soft` (m, >= hard) than before;
    /// returns whether it did.
    #[allow(clippy::too_many_arguments)]
    fn accept(
        &mut self,
        centres: &mut [[f64; 3]],
        grid: &mut Grid,
        i: usize,
        shift: [f64; 3],
        l: f64,
        hard: f64,
        soft: f64,
    ) -> bool {
        let (hard2, soft2) = (hard * hard, soft * soft);
        let old = centres[i];
        let x = [0, 1, 2].map(|a| {
            let c = (old[a] + shift[a]).rem_euclid(l);
            // rem_euclid of a tiny negative number rounds to l itself.
            if c >= l {
                0.0
            } else {
                c
            }
        });
        self.tried += 1;
        // The old count only matters if the new position has close neighbours at all.
        let ok = match grid.count_unless_hard(centres, &x, i, hard2, soft2, l) {
            None => false,
            Some(0) => true,
            Some(k) => {
                k <= grid
                    .count_unless_hard(centres, &old, i, 0.0, soft2, l)
                    .unwrap_or(0)
            }
        };
        if ok {
            let (from, to) = (grid.index(&old), grid.index(&x));
            centres[i] = x;
            grid.moved(i, from, to);
        }
        ok
    }

    /// Up to 30 extra moves for each of the spheres `close` that still has a neighbour closer
    /// than `soft` (m): the last few close pairs of a step would otherwise cost whole sweeps.
    #[allow(clippy::too_many_arguments)]
    fn clear_close_pairs(
        &mut self,
        rng: &mut Rng,
        centres: &mut [[f64; 3]],
        grid: &mut Grid,
        close: &[usize],
        l: f64,
        hard: f64,
        soft: f64,
    ) {
        const TRIES: usize = 30;
        let soft2 = soft * soft;
        for &i in close {
            for _ in 0..TRIES {
                if !grid.any_within(centres, &centres[i], i, soft2, l) {
                    break;
                }
                let moved = self.try_move(rng, centres, grid, i, l, hard, soft);
                self.accepted += usize::from(moved);
            }
        }
    }
}

/// Lattice order of a periodic packing: the largest |sum_j exp(i k x_j)|^2 / N^2 over the
/// axis-aligned wave vectors k = 2 pi m / L, m = 1 ... 60 (the measure of
/// tools/voidage_accuracy_openfoam.py). 1 for a perfect set of lattice planes; for a random
/// (liquid-like) packing about 5 S(k)/N (the largest of 180 exponentially distributed values of
/// mean S(k)/N, S(k) the structure factor, of order 1), i.e. O(1/N).
#[must_use]
pub fn lattice_order(p: &Packing) -> f64 {
    const MODES: usize = 60;
    let n = p.centres.len().max(1) as f64;
    let mut sums = vec![[0.0f64; 2]; 3 * MODES];
    for x in &p.centres {
        for (a, &xa) in x.iter().enumerate() {
            // exp(i m k1 x) as the m-th power of exp(i k1 x): one sin/cos per coordinate.
            let (s1, c1) = (2.0 * std::f64::consts::PI * xa / p.l).sin_cos();
            let (mut re, mut im) = (1.0, 0.0);
            for m in 0..MODES {
                (re, im) = (re * c1 - im * s1, re * s1 + im * c1);
                let e = &mut sums[a * MODES + m];
                e[0] += re;
                e[1] += im;
            }
        }
    }
    sums.iter()
        .map(|[re, im]| (re * re + im * im) / (n * n))
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every pair at least d apart (minimum image), every centre in [0, l).
    fn assert_no_overlap(p: &Packing) {
        let n = p.centres.len();
        for i in 0..n {
            for j in 0..i {
                assert!(
                    dist2(&p.centres[i], &p.centres[j], p.l) >= p.d * p.d,
                    "spheres {i} and {j} overlap"
                );
            }
        }
        assert!(p.centres.iter().flatten().all(|&c| (0.0..p.l).contains(&c)));
    }

    fn count(phi: f64, l: f64, d: f64) -> usize {
        (phi * l * l * l / (std::f64::consts::PI / 6.0 * d * d * d)).round() as usize
    }

    #[test]
    fn packings_do_not_overlap_and_are_reproducible() {
        for phi in [0.1, 0.3, 0.5] {
            let (l, d) = (10.0, 1.0);
            let n = count(phi, l, d);
            let p = pack(l, d, n, 20, 7).unwrap();
            assert_eq!(p.centres.len(), n);
            assert_eq!((p.l, p.d), (l, d));
            assert_no_overlap(&p);
            assert!(
                p.acceptance > 0.05,
                "phi {phi}: acceptance {}",
                p.acceptance
            );
            assert_eq!(pack(l, d, n, 20, 7).unwrap().centres, p.centres);
            assert_ne!(pack(l, d, n, 20, 8).unwrap().centres, p.centres);
        }
        // Few spheres in a small box (fewer than 3 grid cells per side would double count).
        let p = pack(6.67, 1.0, 283, 10, 3).unwrap();
        assert_no_overlap(&p);
        let p = pack(2.5, 1.0, 4, 10, 3).unwrap();
        assert_no_overlap(&p);
    }

    #[test]
    fn dense_packing_is_amorphous() {
        let (l, d) = (10.0, 1.0);
        let n = count(0.5, l, d);
        let p = pack(l, d, n, 0, 11).unwrap();
        assert_no_overlap(&p);
        let s = lattice_order(&p);
        assert!(s < 0.05, "lattice order {s} at solid fraction 0.5");
        eprintln!("lattice order at 0.5, N {n}: {s}");
        // The measure itself: a perfect simple cubic lattice is one set of lattice planes.
        let lattice = Packing {
            l,
            d,
            centres: (0..1000)
                .map(|i| [(i % 10) as f64, ((i / 10) % 10) as f64, (i / 100) as f64])
                .collect(),
            acceptance: 0.0,
        };
        assert!((lattice_order(&lattice) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(matches!(
            pack(1.0, 0.6, 1, 0, 1),
            Err(PackingError::Input(_))
        ));
        assert!(matches!(
            pack(10.0, 1.0, 1200, 0, 1),
            Err(PackingError::Input(_))
        ));
        assert!(matches!(
            pack(-1.0, 0.1, 1, 0, 1),
            Err(PackingError::Input(_))
        ));
    }
}
