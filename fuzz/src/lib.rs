//! Fuzz harness of `coupling-core`: arbitrary bytes -> a structured box mesh, particles, fields
//! and settings -> one coupling step through the validating constructors, as the C++ bridge runs
//! it: `centre`, `divided` and `diffusion` voidage, cell-value and sizeWeighted interpolation,
//! all four force models (two steps), `exchange_fields`, `fluid_momentum_source`,
//! `smooth_exchange`, `diagnostics::sigma`.
//!
//! Two regimes, chosen by the first byte:
//! * **physical** (3 of 4 inputs): every value decoded into its valid range, so every call must
//!   succeed (the diffusion may refuse a stiff request with `TooManySubsteps`) and the results
//!   must satisfy the invariants of `rust-core/tests/properties.rs`: volume conservation,
//!   alpha_f in [alpha_min, 1], interpolation weights summing to 1, finite forces, momentum
//!   balance between `exchange_fields` and the particle forces;
//! * **wild** (1 of 4): the same scene, then up to 8 edits that write raw f64 / i32 bit patterns
//!   from the input into any slice or setting (NaN, inf, subnormal, negative, huge, out-of-range
//!   cells, bad faces, truncated slices). Errors are fine; a panic is not, and whatever is
//!   returned as `Ok` must still keep its documented contract (alpha_f in [alpha_min, 1], forces
//!   finite).
//!
//! Known bugs (pinned by `rust-core/tests/regressions.rs`) are stepped around so that the fuzzer
//! keeps looking for new ones: centres spanning more than ~1e300 m (the `CellCentreIndex::new`
//! hang) are not indexed, a non-finite `exchange_fields` output is accepted when the inputs
//! make k / V_c overflow, the diffusion result is not checked when the PCM solid fraction
//! overflowed (NaN alpha_f), nor the smoothed exchange fields near the top of the f64 range, nor
//! the sizeWeighted weights for radii or coordinates above 1e150 m.

#[path = "../../rust-core/tests/common/mod.rs"]
mod common;

use common::{satellite_cells, solid_in_cells, BoxMesh, SplitMix64};
use coupling_core::forces::VirtualMass;
use coupling_core::particles::sphere_volume;
use coupling_core::voidage::SATELLITES;
use coupling_core::{
    cell_value_scalar, cell_value_vector, compute_forces, diagnostics, exchange_fields,
    fluid_momentum_source, CellCentreIndex, CentreVoidage, CouplingError, DiffusionForm,
    DiffusionVoidage, DividedVoidage, ErgunWenYu, FluidAtParticles, FluidProperties, ForceModel,
    ForceOutputs, MeshView, ParticleView, SizeWeighted, VoidageReport,
};

/// What happened to one input (for the driver's statistics).
#[derive(Debug, Default, Clone, Copy)]
pub struct Outcome {
    /// Wild regime.
    pub wild: bool,
    /// The step ran to the end without an error.
    pub completed: bool,
    /// The first error, if any (its variant name).
    pub error: Option<&'static str>,
}

/// Reads the input front to back; past the end every read is 0.
struct Bytes<'a> {
    data: &'a [u8],
    pos: usize,
}

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        let b = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        b
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }
    fn u64(&mut self) -> u64 {
        let mut b = [0u8; 8];
        for x in &mut b {
            *x = self.u8();
        }
        u64::from_le_bytes(b)
    }
    /// Uniform in [lo, hi].
    fn unit(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * f64::from(self.u16()) / 65535.0
    }
    /// Log-uniform in [lo, hi].
    fn log(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + (hi.ln() - lo.ln()) * f64::from(self.u16()) / 65535.0).exp()
    }
    fn raw_f64(&mut self) -> f64 {
        f64::from_bits(self.u64())
    }
}

#[derive(Debug, Clone)]
struct Scene {
    mesh: BoxMesh,
    positions: Vec<[f64; 3]>,
    velocities: Vec<[f64; 3]>,
    radii: Vec<f64>,
    cells: Vec<i32>,
    u_cell: Vec<[f64; 3]>,
    grad_p_cell: Vec<[f64; 3]>,
    dudt_cell: Vec<[f64; 3]>,
    alpha_min: f64,
    form: DiffusionForm,
    bandwidth: f64,
    threshold: f64,
    steps: usize,
    dt: f64,
    rho: f64,
    nu: f64,
}

fn decode(b: &mut Bytes) -> Scene {
    let dims = [0, 1, 2].map(|_| 1 + usize::from(b.u8() % 8));
    let h = b.log(1e-4, 1.0);
    let mesh = BoxMesh::new(dims, [h, h * b.unit(0.5, 2.0), h * b.unit(0.5, 2.0)]);
    let alpha_min = b.unit(0.01, 0.95);
    let form = [
        DiffusionForm::Paper,
        DiffusionForm::Conservative,
        DiffusionForm::PerClass,
    ][usize::from(b.u8() % 3)];
    let bandwidth = b.log(0.1, 3.0);
    let threshold = b.log(0.05, 2.0);
    let steps = 1 + usize::from(b.u8() % 8);
    let dt = b.log(1e-6, 1e-1);
    let rho = b.log(0.5, 2e4);
    let nu = b.log(1e-7, 1e-3);
    let n = usize::from(b.u8() % 65);
    let ext = mesh.extent();
    let h_min = mesh.h_min();
    let mut s = Scene {
        positions: Vec::with_capacity(n),
        velocities: Vec::with_capacity(n),
        radii: Vec::with_capacity(n),
        cells: Vec::with_capacity(n),
        u_cell: Vec::new(),
        grad_p_cell: Vec::new(),
        dudt_cell: Vec::new(),
        alpha_min,
        form,
        bandwidth,
        threshold,
        steps,
        dt,
        rho,
        nu,
        mesh,
    };
    for _ in 0..n {
        let x = [0, 1, 2].map(|a| b.unit(-0.1, 1.1) * ext[a]);
        let d = b.log(0.02, 4.0) * h_min;
        let kind = b.u8() % 16;
        let v = [0, 1, 2].map(|_| b.unit(-3.0, 3.0));
        let (r, cell) = match kind {
            0 => (0.5 * d, -1),
            1 => (0.0, -1),
            // Particles overhanging the box are located in the nearest cell (as a wall
            // particle is): the host cell is where the centre's locator puts it.
            _ => (0.5 * d, s.mesh.locate(x)),
        };
        s.positions.push(x);
        s.velocities.push(v);
        s.radii.push(r);
        s.cells.push(cell);
    }
    let mut rng = SplitMix64::new(b.u64());
    let nc = s.mesh.n_cells();
    s.u_cell = (0..nc).map(|_| rng.vec3(-3.0, 3.0)).collect();
    s.grad_p_cell = (0..nc).map(|_| rng.vec3(-1e5, 1e5)).collect();
    s.dudt_cell = (0..nc).map(|_| rng.vec3(-50.0, 50.0)).collect();
    s
}

/// Wild edits: raw bit patterns written into any slice or setting.
fn corrupt(s: &mut Scene, b: &mut Bytes) {
    let edits = b.u8() % 9;
    for _ in 0..edits {
        let what = b.u8() % 20;
        let i = usize::from(b.u16());
        let raw = b.raw_f64();
        let bits = raw.to_bits() as i32;
        let nc = s.mesh.n_cells();
        let m = &mut s.mesh;
        match what {
            0 => set(&mut s.positions, i, |x| x[i % 3] = raw),
            1 => set(&mut s.velocities, i, |x| x[i % 3] = raw),
            2 => set(&mut s.radii, i, |x| *x = raw),
            3 => set(&mut s.cells, i, |x| *x = bits),
            4 => set(&mut s.cells, i, |x| *x = (nc + i % 4) as i32),
            5 => set(&mut m.volumes, i, |x| *x = raw),
            6 => set(&mut m.sizes, i, |x| *x = raw),
            7 => set(&mut m.coefficient, i, |x| *x = raw),
            8 => set(&mut m.owner, i, |x| *x = bits),
            9 => {
                if let Some(&o) = m.owner.get(i % m.owner.len().max(1)) {
                    set(&mut m.neighbour, i, |x| *x = o);
                }
            }
            10 => set(&mut m.centres, i, |x| x[i % 3] = raw),
            11 => set(&mut s.u_cell, i, |x| x[i % 3] = raw),
            12 => set(&mut s.grad_p_cell, i, |x| x[i % 3] = raw),
            13 => s.alpha_min = raw,
            14 => s.bandwidth = raw,
            15 => s.dt = raw,
            16 => s.rho = raw,
            17 => {
                s.threshold = raw;
                s.steps = i;
            }
            18 => match i % 6 {
                0 => {
                    s.positions.pop();
                }
                1 => {
                    s.radii.pop();
                }
                2 => {
                    s.cells.pop();
                }
                3 => {
                    m.volumes.pop();
                }
                4 => {
                    m.owner.pop();
                }
                _ => {
                    s.u_cell.pop();
                }
            },
            _ => set(&mut s.cells, i, |x| *x = -1 - (i % 3) as i32),
        }
    }
}

/// Applies `f` to entry `i % len` of `v` (nothing if `v` is empty).
fn set<T>(v: &mut [T], i: usize, f: impl FnOnce(&mut T)) {
    let len = v.len();
    if len > 0 {
        f(&mut v[i % len]);
    }
}

fn name(e: &CouplingError) -> &'static str {
    match e {
        CouplingError::LengthMismatch { .. } => "LengthMismatch",
        CouplingError::NonFinite { .. } => "NonFinite",
        CouplingError::OutOfRange { .. } => "OutOfRange",
        CouplingError::UnknownModel { .. } => "UnknownModel",
        CouplingError::InvalidCell { .. } => "InvalidCell",
        CouplingError::InvalidValue { .. } => "InvalidValue",
        CouplingError::InvalidFace { .. } => "InvalidFace",
        CouplingError::EmptySelection { .. } => "EmptySelection",
        CouplingError::TooManySubsteps { .. } => "TooManySubsteps",
        #[allow(unreachable_patterns)] // variants added to src/ later
        _ => "other",
    }
}

/// Volume conservation and bounds of a voidage result (physical regime), or bounds only (wild).
fn check_voidage(
    what: &str,
    alpha: &[f64],
    volumes: &[f64],
    rep: &VoidageReport,
    a_min: f64,
    strict: bool,
) {
    for (c, &a) in alpha.iter().enumerate() {
        assert!(
            a >= a_min && a <= 1.0,
            "{what}: alpha[{c}] = {a} outside [{a_min}, 1] ({rep:?})"
        );
    }
    if strict {
        let floor: f64 = alpha
            .iter()
            .zip(volumes)
            .filter(|(a, _)| **a < 1.0)
            .map(|(_, v)| v)
            .sum::<f64>()
            * f64::EPSILON;
        let err = (solid_in_cells(alpha, volumes) + rep.clipped_volume - rep.particle_volume).abs();
        assert!(
            err <= 1e-12 * rep.particle_volume + floor,
            "{what}: volume error {err:e} of {:e}",
            rep.particle_volume
        );
    }
}

/// Runs one input. Panics on a violated invariant (the fuzzer's crash).
pub fn run_case(data: &[u8]) -> Outcome {
    let mut b = Bytes { data, pos: 0 };
    let wild = b.u8() % 4 == 3;
    let mut s = decode(&mut b);
    if wild {
        corrupt(&mut s, &mut b);
    }
    let mut outcome = Outcome {
        wild,
        ..Outcome::default()
    };
    match step(&s, !wild) {
        Ok(()) => outcome.completed = true,
        Err(e) => {
            outcome.error = Some(name(&e));
            if !wild {
                assert!(
                    matches!(e, CouplingError::TooManySubsteps { .. }),
                    "valid input rejected: {e}"
                );
            }
        }
    }
    outcome
}

fn step(s: &Scene, strict: bool) -> coupling_core::Result<()> {
    let m = &s.mesh;
    let particles = ParticleView::new(&s.positions, &s.velocities, &s.radii, &s.cells)?;
    let mesh = MeshView::new(&m.centres, &m.volumes)?;
    let topo = coupling_core::MeshTopology::new(
        &m.owner,
        &m.neighbour,
        &m.coefficient,
        &m.volumes,
        &m.sizes,
    )?;
    let n = particles.len();
    let nc = mesh.n_cells();
    let (mut alpha, mut pa) = (vec![0.0; nc], vec![0.0; n]);

    // Voidage: centre, divided, diffusion.
    let centre = CentreVoidage::new(s.alpha_min)?;
    let rep = centre.compute(&particles, &mesh, &mut alpha, &mut pa)?;
    check_voidage("centre", &alpha, &m.volumes, &rep, s.alpha_min, strict);
    let divided = DividedVoidage::new(s.alpha_min)?;
    if n > 0 && particles.radii.iter().all(|r| r.is_finite()) {
        let sat = if strict {
            satellite_cells_of(&divided, m, &particles)
        } else {
            vec![-1; SATELLITES * n]
        };
        let mut alpha_d = vec![0.0; nc];
        let rep = divided.compute(&particles, &m.volumes, &sat, &[], &mut alpha_d, &mut pa)?;
        check_voidage("divided", &alpha_d, &m.volumes, &rep, s.alpha_min, strict);
    }
    let mut diffusion =
        DiffusionVoidage::new(s.alpha_min, s.bandwidth, s.threshold, s.steps, s.form)?;
    let mut alpha_diff = vec![0.0; nc];
    let diffused = match diffusion.compute(&particles, &topo, &mut alpha_diff, &mut pa) {
        Ok(rep) => {
            // Known: an infinite PCM solid fraction diffuses into NaN (tests/regressions.rs,
            // diffusion_returns_nan_fluid_fraction_when_a_solid_fraction_overflows).
            let overflow = !(rep.particle_volume.is_finite() && rep.max_solid_fraction.is_finite());
            if !overflow {
                check_voidage(
                    s.form.name(),
                    &alpha_diff,
                    &m.volumes,
                    &rep,
                    s.alpha_min,
                    strict,
                );
            }
            !overflow
        }
        Err(CouplingError::TooManySubsteps { .. }) if strict => false,
        Err(e) => return Err(e),
    };
    let rep_c = centre.compute(&particles, &mesh, &mut alpha, &mut pa)?;
    let _ = rep_c;

    // Interpolation.
    let u_cell = &s.u_cell;
    let mut u = vec![[0.0; 3]; n];
    let mut alpha_p = vec![0.0; n];
    cell_value_vector(particles.cells, u_cell, &mut u)?;
    cell_value_scalar(particles.cells, &alpha, &mut alpha_p)?;
    let extent_ok = m.centres.iter().flatten().all(|x| x.abs() < 1e300);
    if extent_ok {
        let index = CellCentreIndex::new(&m.centres)?;
        let mut u_sw = vec![[0.0; 3]; n];
        SizeWeighted::interpolate_vector(&particles, &index, u_cell, &mut u_sw)?;
        let mut a_sw = vec![0.0; n];
        SizeWeighted::interpolate_scalar(&particles, &index, &alpha, &mut a_sw)?;
        for (&a, &c) in a_sw.iter().zip(particles.cells) {
            if c >= 0 {
                assert!(
                    a >= s.alpha_min - 1e-12 && a <= 1.0 + 1e-12,
                    "sizeWeighted alpha {a} outside [{}, 1]",
                    s.alpha_min
                );
            }
        }
        let mut w = Vec::new();
        for i in 0..n.min(8) {
            // Known: r^2 or |x - x_c|^2 overflowing gives NaN weights (tests/regressions.rs,
            // size_weighted_weights_are_nan_when_the_radius_squared_overflows).
            let huge = particles.radii[i] > 1e150
                || particles.positions[i].iter().any(|x| x.abs() > 1e150);
            if !huge
                && SizeWeighted::weights(&index, particles.positions[i], particles.radii[i], &mut w)
                    .is_ok()
                && !w.is_empty()
            {
                let sum: f64 = w.iter().map(|p| p.1).sum();
                assert!((sum - 1.0).abs() <= 1e-12, "weights sum to {sum}");
                assert!(w.iter().all(|p| p.1 > 0.0 && p.1 <= 1.0 && p.0 < nc));
            }
        }
    }

    // Forces (two steps, so that the virtual mass has a previous velocity).
    let mut grad_p = vec![[0.0; 3]; n];
    let mut dudt = vec![[0.0; 3]; n];
    cell_value_vector(particles.cells, &s.grad_p_cell, &mut grad_p)?;
    cell_value_vector(particles.cells, &s.dudt_cell, &mut dudt)?;
    let fluid = FluidProperties::new(s.rho, s.nu)?;
    let mut models = vec![
        ForceModel::ErgunWenYuDrag(ErgunWenYu::default()),
        ForceModel::PressureGradient,
        ForceModel::Archimedes {
            gravity: [0.0, 0.0, -9.81],
        },
        ForceModel::VirtualMass(VirtualMass::default()),
    ];
    let at = FluidAtParticles {
        velocity: &u,
        fluid_fraction: &alpha_p,
        pressure_gradient: &grad_p,
        fluid_acceleration: &dudt,
    };
    let (mut total, mut drag, mut k, mut fe) = (
        vec![[0.0; 3]; n],
        vec![[0.0; 3]; n],
        vec![0.0; n],
        vec![[0.0; 3]; n],
    );
    for _ in 0..2 {
        let mut out = ForceOutputs {
            total: &mut total,
            drag: &mut drag,
            drag_coefficient: &mut k,
            exchange_explicit: &mut fe,
        };
        compute_forces(&mut models, &fluid, &particles, &at, s.dt, &mut out)?;
        assert!(
            total
                .iter()
                .chain(&drag)
                .chain(&fe)
                .flatten()
                .all(|x| x.is_finite()),
            "compute_forces returned Ok with a non-finite force"
        );
        assert!(
            k.iter().all(|x| x.is_finite() && *x >= 0.0),
            "bad drag coefficient"
        );
    }

    // Exchange and the momentum balance (cell-value interpolation).
    let (mut ksl, mut us, mut ex) = (vec![0.0; nc], vec![[0.0; 3]; nc], vec![[0.0; 3]; nc]);
    exchange_fields(&particles, &mesh, &k, &fe, &mut ksl, &mut us, &mut ex)?;
    let finite =
        ksl.iter().all(|x| x.is_finite()) && us.iter().chain(&ex).flatten().all(|x| x.is_finite());
    if !finite {
        // Known: k / V_c can overflow (tests/regressions.rs,
        // exchange_fields_returns_ok_with_infinite_ksl_when_k_over_volume_overflows).
        let overflow = (0..n).any(|i| {
            particles.cells[i] >= 0 && {
                let c = particles.cells[i] as usize;
                let kv = k[i] / m.volumes[c];
                !kv.is_finite()
                    || kv > 1e300
                    || norm(fe[i]) / m.volumes[c] > 1e300
                    || k[i] * norm(particles.velocities[i]) > 1e300
            }
        });
        assert!(
            overflow,
            "exchange_fields returned non-finite fields without an overflow"
        );
        return Ok(());
    }
    let source = fluid_momentum_source(&mesh, &ksl, &us, u_cell, &ex);
    if strict {
        let source = source?;
        let mut on = [0.0; 3];
        let mut scale = 0.0;
        for i in 0..n {
            if particles.cells[i] >= 0 {
                for a in 0..3 {
                    on[a] += drag[i][a] + fe[i][a];
                }
                scale += k[i] * (norm(u[i]) + norm(particles.velocities[i])) + norm(fe[i]);
            }
        }
        let residual = norm([0, 1, 2].map(|a| source[a] + on[a]));
        assert!(
            residual <= 1e-10 * scale.max(f64::MIN_POSITIVE),
            "momentum balance: residual {residual:e}, scale {scale:e}"
        );
    }

    // Smoothing of the exchange fields by the diffusion model.
    if diffused {
        let vol = &m.volumes;
        let k0: f64 = ksl.iter().zip(vol).map(|(k, v)| k * v).sum();
        // Known: near the top of the f64 range the smoothing overflows (tests/regressions.rs,
        // smooth_exchange_returns_ok_with_non_finite_ksl_near_overflow).
        let near_overflow = ksl.iter().any(|k| *k > 1e300)
            || us.iter().flatten().any(|u| u.abs() > 1e300)
            || !k0.is_finite();
        match diffusion.smooth_exchange(&topo, &mut ksl, &mut us) {
            _ if near_overflow => {}
            Ok(_) => {
                let k1: f64 = ksl.iter().zip(vol).map(|(k, v)| k * v).sum();
                if strict && k0.is_finite() {
                    assert!(
                        (k1 - k0).abs() <= 1e-12 * k0.max(f64::MIN_POSITIVE),
                        "Ksl {k0} -> {k1}"
                    );
                }
                let low = ksl.iter().copied().fold(f64::INFINITY, f64::min);
                assert!(
                    ksl.iter().all(|x| *x >= 0.0 || x.is_nan()),
                    "negative Ksl after smoothing: min {low:e}, sum V Ksl {k0:e}, strict {strict}, \
                     form {}, {} cells, volumes {:e}..{:e}, coefficients {:?}, alpha_min {}",
                    s.form.name(),
                    nc,
                    vol.iter().copied().fold(f64::INFINITY, f64::min),
                    vol.iter().copied().fold(0.0, f64::max),
                    &m.coefficient[..m.coefficient.len().min(6)],
                    s.alpha_min
                );
            }
            Err(e) if strict => return Err(e),
            Err(_) => {}
        }
    }

    // Diagnostics.
    let volumes: Vec<f64> = particles.radii.iter().map(|&r| sphere_volume(r)).collect();
    let rho_p = vec![2.0 * s.rho.abs().max(1.0); n];
    let selected: Vec<bool> = particles.cells.iter().map(|&c| c >= 0).collect();
    match diagnostics::sigma(&total, &volumes, &rho_p, s.rho, 9.81, &selected) {
        Ok(x) => assert!(x.is_finite() || !strict, "sigma = {x}"),
        Err(CouplingError::EmptySelection { .. }) => {}
        Err(e) if strict => return Err(e),
        Err(_) => {}
    }
    Ok(())
}

fn satellite_cells_of(model: &DividedVoidage, mesh: &BoxMesh, p: &ParticleView) -> Vec<i32> {
    let cloud = common::Cloud {
        positions: p.positions.to_vec(),
        velocities: p.velocities.to_vec(),
        radii: p.radii.to_vec(),
        cells: p.cells.to_vec(),
    };
    satellite_cells(model, mesh, &cloud)
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}
