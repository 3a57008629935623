//! Would explicit dimensional splitting cut the diffusion voidage's cost? A stand-alone check,
//! not shipped code (std only, no solver):
//!
//!     rustc -O -C target-cpu=x86-64-v3 tools/dimensional_splitting.rs -o /tmp/dimensional_splitting
//!     /tmp/dimensional_splitting
//!
//! The shipped integration (rust-core/src/voidage/smoothing.rs) takes n = ceil(tau / dtau_max)
//! explicit Euler sub-steps of the 7-point operator, dtau_max = 0.9 x its positivity limit
//! (h^2 / 6 on a cubic grid, Gamma = 1). A split sub-step applies the three one-dimensional
//! operators one after the other, (I + dtau L_z)(I + dtau L_y)(I + dtau L_x): each factor is
//! conservative and positive up to dtau = h^2 / 2, three times the unsplit limit, and on a
//! uniform grid the three commute, so the split step is the 27-point tensor stencil with the
//! same variance, 2 dtau per axis. Where Gamma varies the factors do not commute (a splitting
//! error of order dtau). Taking dtau up to 2/3 of the one-dimensional limit (the factor's
//! stencil [1/3, 1/3, 1/3] on a uniform grid, which damps the odd-even mode by 3 each time)
//! needs 2.2x fewer sub-steps than the shipped 0.9 x h^2 / 6, but each sub-step is three passes.
//!
//! This prints, on the a-priori benchmark's dense-scene grid (31^3 cubic cells, h = 1,
//! zero-flux walls), for b d / h = 2.5 and 3 (b = 1.25 and 1.5 at d/h = 2, tau = (b d)^2 / 4):
//! - the largest modal error max |P - exp(-tau lambda)| over the 3-D modes;
//! - a unit point source's peak and lowest value after the sub-steps, against the exact
//!   pseudo-time solution's peak (exp(-2 tau) I_0(2 tau))^3;
//! - the time of the sub-steps on 5000 point sources of 4.19 (a d/h = 2 sphere each), best of
//!   200 calls, alternating the schemes, with the shipped grid sweep's loop structure (gather
//!   the six faces' fluxes per cell from padded arrays) and a per-axis pass of the same kind.

use std::time::Instant;

const EDGE: usize = 31;
const CELLS: usize = EDGE * EDGE * EDGE;
const PAD: usize = EDGE * EDGE;
const STRIDES: [usize; 3] = [1, EDGE, EDGE * EDGE];

/// Sub-steps and their length for pseudo-time `tau` with steps of at most `dtau_max`.
fn substeps(tau: f64, dtau_max: f64) -> (usize, f64) {
    let n = (tau / dtau_max).ceil() as usize;
    (n, tau / n as f64)
}

/// Largest |P - exp(-tau lambda)| over the modes, lambda_a = 4 sin^2(theta_a / 2) per axis.
fn modal_error(split: bool, n: usize, dtau: f64) -> f64 {
    let tau = n as f64 * dtau;
    let samples = 60;
    let mut worst: f64 = 0.0;
    for i in 0..=samples {
        for j in 0..=i {
            for k in 0..=j {
                let l = [i, j, k].map(|m| 4.0 * m as f64 / samples as f64);
                let p = if split {
                    l.iter()
                        .map(|&la| (1.0 - dtau * la).powi(n as i32))
                        .product::<f64>()
                } else {
                    (1.0 - dtau * (l[0] + l[1] + l[2])).powi(n as i32)
                };
                worst = worst.max((p - (-tau * (l[0] + l[1] + l[2])).exp()).abs());
            }
        }
    }
    worst
}

/// exp(-2 t) I_0(2 t): the exact one-dimensional kernel's centre value (h = 1).
fn exact_centre_1d(t: f64) -> f64 {
    let (mut term, mut sum) = (1.0_f64, 1.0_f64);
    for m in 1..200 {
        term *= t * t / (m as f64 * m as f64);
        sum += term;
    }
    (-2.0 * t).exp() * sum
}

/// Conductance of the face from cell c to c + s_a (0 at the upper wall), padded below by PAD.
fn conductances() -> [Vec<f64>; 3] {
    let mut k = [
        vec![0.0; CELLS + PAD],
        vec![0.0; CELLS + PAD],
        vec![0.0; CELLS + PAD],
    ];
    for c in 0..CELLS {
        let ijk = [c % EDGE, (c / EDGE) % EDGE, c / (EDGE * EDGE)];
        for a in 0..3 {
            if ijk[a] + 1 < EDGE {
                k[a][PAD + c] = 1.0;
            }
        }
    }
    k
}

/// The shipped grid sweep's structure: each cell gathers its six faces' fluxes.
struct Unsplit {
    source: Vec<f64>,
    k: [Vec<f64>; 3],
}

impl Unsplit {
    fn run(&mut self, field: &mut [f64], steps: usize, dtau: f64) {
        let n = CELLS;
        for _ in 0..steps {
            self.source[PAD..PAD + n].copy_from_slice(field);
            let src = &self.source;
            let at = |o: usize| &src[o..o + n];
            let [sx, sy, sz] = STRIDES;
            let (lz, ly, lx) = (at(PAD - sz), at(PAD - sy), at(PAD - sx));
            let (ux, uy, uz, centre) = (at(PAD + sx), at(PAD + sy), at(PAD + sz), at(PAD));
            let k = |a: usize, o: usize| &self.k[a][o..o + n];
            let (klz, kly, klx) = (k(2, PAD - sz), k(1, PAD - sy), k(0, PAD - sx));
            let (kux, kuy, kuz) = (k(0, PAD), k(1, PAD), k(2, PAD));
            for c in 0..n {
                let own = centre[c];
                let mut r = 0.0;
                for (kf, across) in [
                    (klz[c], lz[c]),
                    (kly[c], ly[c]),
                    (klx[c], lx[c]),
                    (kux[c], ux[c]),
                    (kuy[c], uy[c]),
                    (kuz[c], uz[c]),
                ] {
                    r += kf * (across - own);
                }
                field[c] += r * dtau;
            }
        }
    }
}

/// The split sub-step: one pass per axis between two padded buffers.
struct Split {
    current: Vec<f64>,
    next: Vec<f64>,
    k: [Vec<f64>; 3],
}

impl Split {
    fn run(&mut self, field: &mut [f64], steps: usize, dtau: f64) {
        let n = CELLS;
        self.current[PAD..PAD + n].copy_from_slice(field);
        for _ in 0..steps {
            for a in 0..3 {
                let s = STRIDES[a];
                let src = &self.current;
                let (lower, upper, centre) = (
                    &src[PAD - s..PAD - s + n],
                    &src[PAD + s..PAD + s + n],
                    &src[PAD..PAD + n],
                );
                let (k_lower, k_upper) =
                    (&self.k[a][PAD - s..PAD - s + n], &self.k[a][PAD..PAD + n]);
                let out = &mut self.next[PAD..PAD + n];
                for c in 0..n {
                    let own = centre[c];
                    let mut r = 0.0;
                    r += k_lower[c] * (lower[c] - own);
                    r += k_upper[c] * (upper[c] - own);
                    out[c] = own + r * dtau;
                }
                std::mem::swap(&mut self.current, &mut self.next);
            }
        }
        field.copy_from_slice(&self.current[PAD..PAD + n]);
    }
}

fn main() {
    let mut unsplit = Unsplit {
        source: vec![0.0; CELLS + 2 * PAD],
        k: conductances(),
    };
    let mut split = Split {
        current: vec![0.0; CELLS + 2 * PAD],
        next: vec![0.0; CELLS + 2 * PAD],
        k: conductances(),
    };
    // 5000 point sources of a d/h = 2 sphere's volume at pseudo-random cells (overlaps allowed).
    let mut state = 2023_u64;
    let mut pcm = vec![0.0; CELLS];
    for _ in 0..5000 {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        pcm[((state >> 11) as f64 / (1u64 << 53) as f64 * CELLS as f64) as usize] +=
            std::f64::consts::PI / 6.0 * 8.0;
    }
    let total: f64 = pcm.iter().sum();
    let centre_cell = 15 + EDGE * (15 + EDGE * 15);
    println!("| b d / h | scheme | sub-steps | modal error | point-source peak / exact | lowest value | conservation | time, us (best of 200, three rounds) |");
    println!("|---|---|---|---|---|---|---|---|");
    for width in [2.5_f64, 3.0] {
        let tau = width * width / 4.0;
        let exact_peak = exact_centre_1d(tau).powi(3);
        let schemes = [
            ("shipped, 7-point", false, substeps(tau, 0.9 / 6.0)),
            ("split, dtau <= h^2 / 3", true, substeps(tau, 1.0 / 3.0)),
            ("split, dtau <= h^2 / 4", true, substeps(tau, 0.25)),
        ];
        let mut times = vec![f64::MAX; schemes.len() * 3];
        let mut rows = Vec::new();
        for (name, is_split, (n, dtau)) in schemes {
            let mut point = vec![0.0; CELLS];
            point[centre_cell] = 1.0;
            let mut field = pcm.clone();
            if is_split {
                split.run(&mut point, n, dtau);
                split.run(&mut field, n, dtau);
            } else {
                unsplit.run(&mut point, n, dtau);
                unsplit.run(&mut field, n, dtau);
            }
            let lowest = point.iter().cloned().fold(f64::MAX, f64::min);
            let conservation = (field.iter().sum::<f64>() - total).abs() / total;
            rows.push((
                name,
                n,
                modal_error(is_split, n, dtau),
                point[centre_cell] / exact_peak,
                lowest,
                conservation,
            ));
        }
        for round in 0..3 {
            for _ in 0..200 {
                for (s, (_, is_split, (n, dtau))) in schemes.iter().enumerate() {
                    let mut field = pcm.clone();
                    let start = Instant::now();
                    if *is_split {
                        split.run(&mut field, *n, *dtau);
                    } else {
                        unsplit.run(&mut field, *n, *dtau);
                    }
                    let t = start.elapsed().as_secs_f64() * 1e6;
                    times[3 * s + round] = times[3 * s + round].min(t);
                }
            }
        }
        for (s, (name, n, error, peak, lowest, conservation)) in rows.into_iter().enumerate() {
            println!(
                "| {width} | {name} | {n} | {error:.3} | {peak:.3} | {lowest:.1e} | {conservation:.1e} | {:.0}, {:.0}, {:.0} |",
                times[3 * s], times[3 * s + 1], times[3 * s + 2]
            );
        }
    }
}
