//! Property tests of the `coupling-core` API (issue 6 item 2): random structured box meshes, random
//! particles (fine and coarse, located, off-rank and empty slots), random fields.
//!
//! Invariants:
//! * volume conservation of `centre`, `divided` and `diffusion` (every form):
//!   |sum_c (1 - alpha_c) V_c + clipped - V_particles| <= 1e-12 V_particles + eps sum_{alpha_c < 1} V_c
//!   (the second term is the rounding floor of storing alpha_f = 1 - a instead of a: it only
//!   matters below a mean solid fraction of about 1e-4);
//! * alpha_f in [alpha_min, 1] and finite, particle fluid fraction = host-cell value;
//! * `SizeWeighted::weights` sum to 1, are 1/d-proportional and cover exactly the centres inside
//!   the particle (checked against brute force);
//! * forces finite, k_d >= 0, zero off-rank;
//! * permuted particle order gives the permuted result (bitwise for per-particle kernels, 1e-12
//!   for the sums in voidage and exchange);
//! * fluid momentum source + sum of the exchanged particle forces = 0 to 1e-10;
//! * invalid input returns `Err` (never a panic) at the first call that can see it.
//!
//! Case count: `PROPTEST_CASES` overrides the per-property default below (the whole file runs in
//! a few seconds in `cargo test --release`).

mod common;

use std::panic::{catch_unwind, AssertUnwindSafe};

use common::{satellite_cells, solid_in_cells, BoxMesh, Cloud, SplitMix64};
use coupling_core::diagnostics;
use coupling_core::forces::VirtualMass;
use coupling_core::particles::sphere_volume;
use coupling_core::{
    cell_value_scalar, cell_value_vector, compute_forces, exchange_fields, fluid_momentum_source,
    CellCentreIndex, CentreVoidage, CouplingError, DiffusionForm, DiffusionVoidage, DividedVoidage,
    ErgunWenYu, FluidAtParticles, FluidProperties, ForceModel, ForceOutputs, MeshTopology,
    MeshView, ParticleView, SizeWeighted, VoidageReport,
};
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::TestCaseError;

const FORMS: [DiffusionForm; 3] = [
    DiffusionForm::Paper,
    DiffusionForm::Conservative,
    DiffusionForm::PerClass,
];

fn config(cases: u32) -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(cases);
    ProptestConfig {
        cases,
        max_shrink_iters: 2_000,
        ..ProptestConfig::default()
    }
}

// ---------------------------------------------------------------------------------------------
// Scenes
// ---------------------------------------------------------------------------------------------

/// A random case: mesh, particles, cell fields.
#[derive(Debug, Clone)]
struct Scene {
    mesh: BoxMesh,
    cloud: Cloud,
    /// Interstitial fluid velocity per cell, m/s.
    u_cell: Vec<[f64; 3]>,
    /// grad p per cell, Pa/m.
    grad_p_cell: Vec<[f64; 3]>,
    /// Du/Dt per cell, m/s^2.
    dudt_cell: Vec<[f64; 3]>,
    alpha_min: f64,
}

/// One particle: position as fractions of the box, log(d / h_min), kind (0: off-rank,
/// 1: empty slot, else located), velocity.
type ParticleSpec = ([f64; 3], f64, u8, [f64; 3]);

fn particle_spec() -> impl Strategy<Value = ParticleSpec> {
    (
        [0.0..1.0_f64, 0.0..1.0_f64, 0.0..1.0_f64],
        0.05_f64.ln()..3.0_f64.ln(),
        0u8..16,
        [-1.0..1.0_f64, -1.0..1.0_f64, -1.0..1.0_f64],
    )
}

fn box_mesh() -> impl Strategy<Value = BoxMesh> {
    (
        [1usize..=7, 1usize..=7, 1usize..=7],
        1e-3_f64.ln()..1e-1_f64.ln(),
        [0.5..2.0_f64, 0.5..2.0_f64],
    )
        .prop_map(|(dims, ln_h, aspect)| {
            let h = ln_h.exp();
            BoxMesh::new(dims, [h, h * aspect[0], h * aspect[1]])
        })
}

fn scene_with(max_particles: usize) -> impl Strategy<Value = Scene> {
    (
        box_mesh(),
        prop::collection::vec(particle_spec(), 0..max_particles),
        0.05..0.6_f64,
        any::<u64>(),
    )
        .prop_map(|(mesh, specs, alpha_min, seed)| {
            let ext = mesh.extent();
            let h = mesh.h_min();
            let mut cloud = Cloud::default();
            for (frac, ln_ratio, kind, v) in specs {
                let x = [0, 1, 2].map(|a| frac[a] * ext[a]);
                let r = 0.5 * ln_ratio.exp() * h;
                match kind {
                    0 => cloud.push(x, v, r, -1),
                    1 => cloud.push(x, v, 0.0, -1),
                    _ => cloud.push(x, v, r, mesh.locate(x)),
                }
            }
            let mut rng = SplitMix64::new(seed);
            let n = mesh.n_cells();
            let u_cell = (0..n).map(|_| rng.vec3(-1.0, 1.0)).collect();
            let grad_p_cell = (0..n).map(|_| rng.vec3(-1e4, 1e4)).collect();
            let dudt_cell = (0..n).map(|_| rng.vec3(-10.0, 10.0)).collect();
            Scene {
                mesh,
                cloud,
                u_cell,
                grad_p_cell,
                dudt_cell,
                alpha_min,
            }
        })
}

fn scene() -> impl Strategy<Value = Scene> {
    scene_with(80)
}

/// Diffusion settings: form, bandwidth b / d, size-ratio threshold, minimum sub-steps. With
/// d / h <= 3 and b / d <= 2 the stability limit needs at most 60 sub-steps.
fn diffusion_settings() -> impl Strategy<Value = (DiffusionForm, f64, f64, usize)> {
    (
        prop::sample::select(FORMS.to_vec()),
        0.25..2.0_f64,
        0.1..1.0_f64,
        1usize..4,
    )
}

fn scene_and_permutation() -> impl Strategy<Value = (Scene, Vec<usize>)> {
    scene().prop_flat_map(|s| {
        let n = s.cloud.len();
        (Just(s), Just((0..n).collect::<Vec<_>>()).prop_shuffle())
    })
}

// ---------------------------------------------------------------------------------------------
// Pipeline pieces
// ---------------------------------------------------------------------------------------------

fn water() -> FluidProperties {
    FluidProperties::new(1000.0, 1e-6).unwrap()
}

fn all_models() -> Vec<ForceModel> {
    vec![
        ForceModel::ErgunWenYuDrag(ErgunWenYu::default()),
        ForceModel::PressureGradient,
        ForceModel::Archimedes {
            gravity: [0.0, 0.0, -9.81],
        },
        ForceModel::VirtualMass(VirtualMass::default()),
    ]
}

#[derive(Debug, Clone, PartialEq)]
struct Voidage {
    alpha: Vec<f64>,
    particle_alpha: Vec<f64>,
    report: VoidageReport,
}

fn centre(scene: &Scene, cloud: &Cloud) -> Voidage {
    let mut alpha = vec![f64::NAN; scene.mesh.n_cells()];
    let mut particle_alpha = vec![f64::NAN; cloud.len()];
    let report = CentreVoidage::new(scene.alpha_min)
        .unwrap()
        .compute(
            &cloud.view(),
            &scene.mesh.view(),
            &mut alpha,
            &mut particle_alpha,
        )
        .unwrap();
    Voidage {
        alpha,
        particle_alpha,
        report,
    }
}

fn divided(scene: &Scene, cloud: &Cloud) -> Voidage {
    let model = DividedVoidage::new(scene.alpha_min).unwrap();
    let sat = satellite_cells(&model, &scene.mesh, cloud);
    let mut alpha = vec![f64::NAN; scene.mesh.n_cells()];
    let mut particle_alpha = vec![f64::NAN; cloud.len()];
    let report = model
        .compute(
            &cloud.view(),
            &scene.mesh.volumes,
            &sat,
            &[],
            &mut alpha,
            &mut particle_alpha,
        )
        .unwrap();
    Voidage {
        alpha,
        particle_alpha,
        report,
    }
}

fn diffusion(
    model: &mut DiffusionVoidage,
    scene: &Scene,
    cloud: &Cloud,
) -> coupling_core::Result<Voidage> {
    let mut alpha = vec![f64::NAN; scene.mesh.n_cells()];
    let mut particle_alpha = vec![f64::NAN; cloud.len()];
    let report = model.compute(
        &cloud.view(),
        &scene.mesh.topology(),
        &mut alpha,
        &mut particle_alpha,
    )?;
    Ok(Voidage {
        alpha,
        particle_alpha,
        report,
    })
}

/// Fluid quantities at the particles, by cell value (`size_weighted == false`) or sizeWeighted.
#[derive(Debug, Clone, PartialEq)]
struct AtParticles {
    u: Vec<[f64; 3]>,
    alpha: Vec<f64>,
    grad_p: Vec<[f64; 3]>,
    dudt: Vec<[f64; 3]>,
}

fn at_particles(
    scene: &Scene,
    cloud: &Cloud,
    alpha_cell: &[f64],
    size_weighted: bool,
) -> AtParticles {
    let n = cloud.len();
    let mut at = AtParticles {
        u: vec![[f64::NAN; 3]; n],
        alpha: vec![f64::NAN; n],
        grad_p: vec![[f64::NAN; 3]; n],
        dudt: vec![[f64::NAN; 3]; n],
    };
    if size_weighted {
        let index = CellCentreIndex::new(&scene.mesh.centres).unwrap();
        let p = cloud.view();
        SizeWeighted::interpolate_vector(&p, &index, &scene.u_cell, &mut at.u).unwrap();
        SizeWeighted::interpolate_scalar(&p, &index, alpha_cell, &mut at.alpha).unwrap();
        SizeWeighted::interpolate_vector(&p, &index, &scene.grad_p_cell, &mut at.grad_p).unwrap();
        SizeWeighted::interpolate_vector(&p, &index, &scene.dudt_cell, &mut at.dudt).unwrap();
    } else {
        let c = &cloud.cells;
        cell_value_vector(c, &scene.u_cell, &mut at.u).unwrap();
        cell_value_scalar(c, alpha_cell, &mut at.alpha).unwrap();
        cell_value_vector(c, &scene.grad_p_cell, &mut at.grad_p).unwrap();
        cell_value_vector(c, &scene.dudt_cell, &mut at.dudt).unwrap();
    }
    at
}

#[derive(Debug, Clone, PartialEq)]
struct Forces {
    total: Vec<[f64; 3]>,
    drag: Vec<[f64; 3]>,
    k: Vec<f64>,
    explicit: Vec<[f64; 3]>,
}

fn forces(
    models: &mut [ForceModel],
    cloud: &Cloud,
    at: &AtParticles,
    dt: f64,
) -> coupling_core::Result<Forces> {
    let n = cloud.len();
    let mut f = Forces {
        total: vec![[f64::NAN; 3]; n],
        drag: vec![[f64::NAN; 3]; n],
        k: vec![f64::NAN; n],
        explicit: vec![[f64::NAN; 3]; n],
    };
    let view = FluidAtParticles {
        velocity: &at.u,
        fluid_fraction: &at.alpha,
        pressure_gradient: &at.grad_p,
        fluid_acceleration: &at.dudt,
    };
    compute_forces(
        models,
        &water(),
        &cloud.view(),
        &view,
        dt,
        &mut ForceOutputs {
            total: &mut f.total,
            drag: &mut f.drag,
            drag_coefficient: &mut f.k,
            exchange_explicit: &mut f.explicit,
        },
    )?;
    Ok(f)
}

#[derive(Debug, Clone, PartialEq)]
struct Exchange {
    ksl: Vec<f64>,
    us: Vec<[f64; 3]>,
    explicit_source: Vec<[f64; 3]>,
    report: coupling_core::ExchangeReport,
}

fn exchange(scene: &Scene, cloud: &Cloud, f: &Forces) -> Exchange {
    let n = scene.mesh.n_cells();
    let mut e = Exchange {
        ksl: vec![f64::NAN; n],
        us: vec![[f64::NAN; 3]; n],
        explicit_source: vec![[f64::NAN; 3]; n],
        report: Default::default(),
    };
    e.report = exchange_fields(
        &cloud.view(),
        &scene.mesh.view(),
        &f.k,
        &f.explicit,
        &mut e.ksl,
        &mut e.us,
        &mut e.explicit_source,
    )
    .unwrap();
    e
}

// ---------------------------------------------------------------------------------------------
// Checks
// ---------------------------------------------------------------------------------------------

fn located_volume(cloud: &Cloud) -> (f64, usize) {
    let mut v = 0.0;
    let mut n = 0;
    for (r, c) in cloud.radii.iter().zip(&cloud.cells) {
        if *c >= 0 {
            v += sphere_volume(*r);
            n += 1;
        }
    }
    (v, n)
}

fn check_voidage(
    what: &str,
    scene: &Scene,
    cloud: &Cloud,
    v: &Voidage,
) -> Result<(), TestCaseError> {
    let volumes = &scene.mesh.volumes;
    let in_cells = solid_in_cells(&v.alpha, volumes);
    let rep = &v.report;
    let floor: f64 = v
        .alpha
        .iter()
        .zip(volumes)
        .filter(|(a, _)| **a < 1.0)
        .map(|(_, vol)| vol)
        .sum::<f64>()
        * f64::EPSILON;
    let err = (in_cells + rep.clipped_volume - rep.particle_volume).abs();
    prop_assert!(
        err <= 1e-12 * rep.particle_volume + floor,
        "{what}: volume error {err:e} of {:e} (floor {floor:e})",
        rep.particle_volume
    );
    let (vp, located) = located_volume(cloud);
    prop_assert_eq!(rep.located, located, "{}: located count", what);
    prop_assert!(
        (rep.particle_volume - vp).abs() <= 1e-12 * vp,
        "{what}: particle volume {} vs {vp}",
        rep.particle_volume
    );
    prop_assert!(rep.clipped_cells <= scene.mesh.n_cells());
    for (c, &a) in v.alpha.iter().enumerate() {
        prop_assert!(
            a.is_finite() && a >= scene.alpha_min && a <= 1.0,
            "{what}: alpha[{c}] = {a} outside [{}, 1]",
            scene.alpha_min
        );
    }
    for (i, (&pa, &c)) in v.particle_alpha.iter().zip(&cloud.cells).enumerate() {
        let expect = if c >= 0 { v.alpha[c as usize] } else { 1.0 };
        prop_assert_eq!(pa.to_bits(), expect.to_bits(), "{}: particle {}", what, i);
    }
    Ok(())
}

/// Two particles (located or not: `perClass` forms its classes over every non-empty slot) whose
/// diameters differ, but by less than twice the class tolerance (1e-6 relative), so that their
/// grouping depends on which comes first.
fn has_near_equal_diameters(cloud: &Cloud) -> bool {
    let mut d: Vec<f64> = cloud
        .radii
        .iter()
        .filter(|&&r| r > 0.0)
        .map(|r| 2.0 * r)
        .collect();
    d.sort_by(f64::total_cmp);
    d.windows(2)
        .any(|w| w[1] != w[0] && w[1] - w[0] <= 2e-6 * w[1])
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs()).max(f64::MIN_POSITIVE)
}

fn close3(a: [f64; 3], b: [f64; 3], abs: f64) -> bool {
    (0..3).all(|k| (a[k] - b[k]).abs() <= abs)
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn all_finite3(v: &[[f64; 3]]) -> bool {
    v.iter().flatten().all(|x| x.is_finite())
}

// ---------------------------------------------------------------------------------------------
// Voidage
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config(1024))]

    #[test]
    fn centre_voidage_conserves_volume_and_bounds(s in scene()) {
        let v = centre(&s, &s.cloud);
        check_voidage("centre", &s, &s.cloud, &v)?;
    }

    #[test]
    fn divided_voidage_conserves_volume_and_bounds(s in scene()) {
        let v = divided(&s, &s.cloud);
        check_voidage("divided", &s, &s.cloud, &v)?;
    }

    #[test]
    fn diffusion_voidage_conserves_volume_and_bounds(
        s in scene(),
        (form, bandwidth, threshold, steps) in diffusion_settings(),
    ) {
        let mut model = DiffusionVoidage::new(s.alpha_min, bandwidth, threshold, steps, form).unwrap();
        let v = diffusion(&mut model, &s, &s.cloud).unwrap();
        check_voidage(form.name(), &s, &s.cloud, &v)?;
        // The scratch state carried between calls does not change the result.
        let again = diffusion(&mut model, &s, &s.cloud).unwrap();
        prop_assert_eq!(&again, &v);
        // Without a coarse particle the result is PCM, bitwise.
        let coarse = s.cloud.radii.iter().zip(&s.cloud.cells).any(|(r, &c)| {
            c >= 0 && 2.0 * r >= threshold * s.mesh.sizes[c as usize]
        });
        if !coarse {
            prop_assert_eq!(v, centre(&s, &s.cloud));
            prop_assert_eq!(model.last_substeps(), 0);
        }
    }

    /// Every form on the same scene: all conserve and bound; smoothing the exchange fields
    /// conserves sum V Ksl and sum V Ksl Us.
    #[test]
    fn diffusion_smoothing_of_exchange_fields_conserves(
        s in scene(),
        bandwidth in 0.25..2.0_f64,
    ) {
        for form in FORMS {
            let mut model = DiffusionVoidage::new(s.alpha_min, bandwidth, 0.2, 1, form).unwrap();
            let v = diffusion(&mut model, &s, &s.cloud).unwrap();
            check_voidage(form.name(), &s, &s.cloud, &v)?;
            let at = at_particles(&s, &s.cloud, &v.alpha, false);
            let f = forces(&mut all_models(), &s.cloud, &at, 1e-3).unwrap();
            let mut e = exchange(&s, &s.cloud, &f);
            let vol = &s.mesh.volumes;
            let k0: f64 = e.ksl.iter().zip(vol).map(|(k, v)| k * v).sum();
            let m0 = [0, 1, 2].map(|d| (0..vol.len()).map(|c| e.ksl[c] * e.us[c][d] * vol[c]).sum::<f64>());
            model.smooth_exchange(&s.mesh.topology(), &mut e.ksl, &mut e.us).unwrap();
            let k1: f64 = e.ksl.iter().zip(vol).map(|(k, v)| k * v).sum();
            prop_assert!((k1 - k0).abs() <= 1e-12 * k0.max(f64::MIN_POSITIVE), "{} Ksl {k0} -> {k1}", form.name());
            for (d, before) in m0.iter().enumerate() {
                let after: f64 = (0..vol.len()).map(|c| e.ksl[c] * e.us[c][d] * vol[c]).sum();
                prop_assert!((after - before).abs() <= 1e-12 * k0.max(f64::MIN_POSITIVE), "{} momentum[{d}]", form.name());
            }
            prop_assert!(e.ksl.iter().all(|k| k.is_finite() && *k >= 0.0));
            prop_assert!(all_finite3(&e.us));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Interpolation
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config(1024))]

    /// Weights against brute force over all centres, for the default bucket size and a random one.
    #[test]
    fn size_weighted_weights_sum_to_one_and_cover_the_sphere(
        mesh in box_mesh(),
        points in prop::collection::vec(([-0.2..1.2_f64, -0.2..1.2_f64, -0.2..1.2_f64], 0.02..4.0_f64), 1..40),
        bucket_factor in prop::option::of(0.3..3.0_f64),
    ) {
        let index = match bucket_factor {
            None => CellCentreIndex::new(&mesh.centres).unwrap(),
            Some(f) => match CellCentreIndex::with_bucket_size(&mesh.centres, f * mesh.h_min()) {
                Ok(index) => index,
                Err(CouplingError::OutOfRange { key: "bucketSize", .. }) => return Ok(()),
                Err(e) => return Err(TestCaseError::fail(e.to_string())),
            },
        };
        let ext = mesh.extent();
        let mut w = Vec::new();
        for (frac, ratio) in points {
            let x = [0, 1, 2].map(|a| frac[a] * ext[a]);
            let r = ratio * mesh.h_min();
            SizeWeighted::weights(&index, x, r, &mut w).unwrap();
            let dist = |c: usize| {
                let d = [0, 1, 2].map(|a| mesh.centres[c][a] - x[a]);
                (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
            };
            let inside: Vec<usize> = (0..mesh.n_cells()).filter(|&c| dist(c) <= r).collect();
            let exact = inside.iter().any(|&c| dist(c) <= 1e-12 * r);
            if exact {
                prop_assert_eq!(w.len(), 1);
                prop_assert_eq!(w[0].1, 1.0);
                continue;
            }
            // Same set of cells, except centres within round-off of the sphere surface.
            let got: Vec<usize> = w.iter().map(|p| p.0).collect();
            for &c in &inside {
                prop_assert!(got.contains(&c) || (dist(c) - r).abs() <= 1e-12 * r, "missed cell {c}");
            }
            for &c in &got {
                prop_assert!(inside.contains(&c) || (dist(c) - r).abs() <= 1e-12 * r, "extra cell {c}");
            }
            let mut sorted = got.clone();
            sorted.sort_unstable();
            sorted.dedup();
            prop_assert_eq!(sorted.len(), got.len(), "duplicate cells");
            if w.is_empty() {
                continue;
            }
            let sum: f64 = w.iter().map(|p| p.1).sum();
            prop_assert!((sum - 1.0).abs() <= 1e-12, "weights sum to {sum}");
            let wd0 = w[0].1 * dist(w[0].0);
            for &(c, wc) in &w {
                prop_assert!(wc > 0.0 && wc <= 1.0, "weight {wc}");
                prop_assert!(close(wc * dist(c), wd0, 1e-12), "weights not proportional to 1/d");
            }
        }
    }

    /// Interpolation reproduces a constant, stays inside the range of the field (convex weights),
    /// and is zero off-rank.
    #[test]
    fn interpolation_is_convex_and_reproduces_constants(s in scene(), k in [-5.0..5.0_f64, -5.0..5.0_f64, -5.0..5.0_f64]) {
        let n_cells = s.mesh.n_cells();
        let index = CellCentreIndex::new(&s.mesh.centres).unwrap();
        let p = s.cloud.view();
        let constant = vec![k; n_cells];
        let mut out = vec![[f64::NAN; 3]; s.cloud.len()];
        SizeWeighted::interpolate_vector(&p, &index, &constant, &mut out).unwrap();
        let mut cv = vec![[f64::NAN; 3]; s.cloud.len()];
        cell_value_vector(&s.cloud.cells, &constant, &mut cv).unwrap();
        for (i, &c) in s.cloud.cells.iter().enumerate() {
            if c < 0 {
                prop_assert_eq!(out[i], [0.0; 3]);
                prop_assert_eq!(cv[i], [0.0; 3]);
            } else {
                prop_assert!(close3(out[i], k, 1e-12 * (1.0 + norm(k))), "{:?} vs {k:?}", out[i]);
                prop_assert_eq!(cv[i], k);
            }
        }
        let lo = s.u_cell.iter().flatten().fold(f64::INFINITY, |m, &x| m.min(x));
        let hi = s.u_cell.iter().flatten().fold(f64::NEG_INFINITY, |m, &x| m.max(x));
        SizeWeighted::interpolate_vector(&p, &index, &s.u_cell, &mut out).unwrap();
        for (i, &c) in s.cloud.cells.iter().enumerate() {
            if c >= 0 {
                for x in out[i] {
                    prop_assert!(x >= lo - 1e-12 && x <= hi + 1e-12);
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Forces and exchange
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config(1024))]

    /// All four models, two consecutive steps (virtual mass with a previous velocity), cell-value
    /// or sizeWeighted interpolation of a PCM or diffused fluid fraction.
    #[test]
    fn forces_are_finite(
        s in scene(),
        size_weighted in any::<bool>(),
        diffused in any::<bool>(),
        dt in 1e-5..1e-2_f64,
        dv in [-0.1..0.1_f64, -0.1..0.1_f64, -0.1..0.1_f64],
    ) {
        let alpha = if diffused {
            let mut m = DiffusionVoidage::new(s.alpha_min, 1.0, 0.2, 1, DiffusionForm::Conservative).unwrap();
            diffusion(&mut m, &s, &s.cloud).unwrap().alpha
        } else {
            centre(&s, &s.cloud).alpha
        };
        let at = at_particles(&s, &s.cloud, &alpha, size_weighted);
        let mut models = all_models();
        let mut cloud = s.cloud.clone();
        for step in 0..2 {
            let f = forces(&mut models, &cloud, &at, dt).unwrap();
            prop_assert!(all_finite3(&f.total) && all_finite3(&f.drag) && all_finite3(&f.explicit));
            for (i, &c) in cloud.cells.iter().enumerate() {
                prop_assert!(f.k[i].is_finite() && f.k[i] >= 0.0, "step {step}: k[{i}] = {}", f.k[i]);
                if c < 0 {
                    prop_assert_eq!(f.total[i], [0.0; 3]);
                    prop_assert_eq!(f.drag[i], [0.0; 3]);
                    prop_assert_eq!(f.k[i], 0.0);
                    prop_assert_eq!(f.explicit[i], [0.0; 3]);
                } else {
                    prop_assert!(f.k[i] > 0.0, "located particle without drag");
                }
            }
            for v in &mut cloud.velocities {
                for a in 0..3 {
                    v[a] += dv[a];
                }
            }
        }
    }

    /// Newton's third law through the exchange fields: with cell-value interpolation the fluid
    /// momentum source equals minus the drag + explicit (virtual-mass) forces on the particles,
    /// to 1e-10 of the magnitude of the summed terms, sum_p k_p (|u_p| + |v_p|) + |F_expl,p|.
    #[test]
    fn exchange_balances_particle_forces(
        s in scene(),
        diffused in any::<bool>(),
        dt in 1e-5..1e-2_f64,
    ) {
        let alpha = if diffused {
            let mut m = DiffusionVoidage::new(s.alpha_min, 1.0, 0.2, 1, DiffusionForm::Paper).unwrap();
            diffusion(&mut m, &s, &s.cloud).unwrap().alpha
        } else {
            centre(&s, &s.cloud).alpha
        };
        let at = at_particles(&s, &s.cloud, &alpha, false);
        let mut models = all_models();
        let _ = forces(&mut models, &s.cloud, &at, dt).unwrap();
        let mut moved = s.cloud.clone();
        for v in &mut moved.velocities {
            v[2] += 0.05;
        }
        let f = forces(&mut models, &moved, &at, dt).unwrap();
        let e = exchange(&s, &moved, &f);
        let source = fluid_momentum_source(&s.mesh.view(), &e.ksl, &e.us, &s.u_cell, &e.explicit_source).unwrap();
        let mut on = [0.0; 3];
        let mut scale = 0.0;
        let (mut k_sum, mut kv) = (0.0, [0.0; 3]);
        for i in 0..moved.len() {
            if moved.cells[i] < 0 {
                continue;
            }
            for a in 0..3 {
                on[a] += f.drag[i][a] + f.explicit[i][a];
                kv[a] += f.k[i] * moved.velocities[i][a];
            }
            k_sum += f.k[i];
            scale += f.k[i] * (norm(at.u[i]) + norm(moved.velocities[i])) + norm(f.explicit[i]);
        }
        let residual = norm([0, 1, 2].map(|a| source[a] + on[a]));
        prop_assert!(residual <= 1e-10 * scale.max(f64::MIN_POSITIVE), "residual {residual:e} vs scale {scale:e}");
        // The report's totals are the volume integrals of the fields.
        let vol = &s.mesh.volumes;
        let ksl_v: f64 = e.ksl.iter().zip(vol).map(|(k, v)| k * v).sum();
        prop_assert!(close(e.report.total_drag_coefficient, k_sum, 1e-12));
        prop_assert!(close(ksl_v, k_sum, 1e-12) || k_sum == 0.0);
        let scale_kv = moved.velocities.iter().zip(&f.k).map(|(v, k)| k * norm(*v)).sum::<f64>();
        for (a, &kv_a) in kv.iter().enumerate() {
            let field: f64 = (0..vol.len()).map(|c| e.ksl[c] * e.us[c][a] * vol[c]).sum();
            prop_assert!((e.report.drag_weighted_velocity[a] - kv_a).abs() <= 1e-12 * scale_kv.max(f64::MIN_POSITIVE));
            prop_assert!((field - kv_a).abs() <= 1e-12 * scale_kv.max(f64::MIN_POSITIVE));
        }
        prop_assert!(e.ksl.iter().all(|k| k.is_finite() && *k >= 0.0));
        prop_assert!(all_finite3(&e.us) && all_finite3(&e.explicit_source));
    }
}

// ---------------------------------------------------------------------------------------------
// Permutation of the particle order
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config(512))]

    #[test]
    fn permuted_particles_give_permuted_results((s, perm) in scene_and_permutation()) {
        let a = &s.cloud;
        let b = a.permuted(&perm);
        let tol = 1e-12;

        // Voidage: cell sums in another order, equal to round-off.
        let mut voidages = vec![
            (centre(&s, a), centre(&s, &b), "centre"),
            (divided(&s, a), divided(&s, &b), "divided"),
        ];
        for form in FORMS {
            if form == DiffusionForm::PerClass && has_near_equal_diameters(a) {
                // Known order dependence, pinned by the ignored regression test
                // `per_class_size_classes_depend_on_particle_order` (tests/regressions.rs).
                continue;
            }
            let mut ma = DiffusionVoidage::new(s.alpha_min, 1.0, 0.2, 2, form).unwrap();
            let mut mb = ma.clone();
            let va = diffusion(&mut ma, &s, a).unwrap();
            let vb = diffusion(&mut mb, &s, &b).unwrap();
            prop_assert_eq!(ma.last_substeps(), mb.last_substeps(), "{}", form.name());
            prop_assert_eq!(ma.last_tau(), mb.last_tau(), "{}: tau", form.name());
            prop_assert_eq!(ma.gamma(), mb.gamma(), "{}: gamma", form.name());
            voidages.push((va, vb, form.name()));
        }
        for (va, vb, what) in &voidages {
            for c in 0..s.mesh.n_cells() {
                prop_assert!((va.alpha[c] - vb.alpha[c]).abs() <= tol, "{what}: alpha[{c}] {} vs {}", va.alpha[c], vb.alpha[c]);
            }
            for (i, &p) in perm.iter().enumerate() {
                prop_assert!((vb.particle_alpha[i] - va.particle_alpha[p]).abs() <= tol);
            }
            let (ra, rb) = (&va.report, &vb.report);
            prop_assert_eq!(ra.located, rb.located);
            prop_assert_eq!(ra.clipped_cells, rb.clipped_cells);
            prop_assert!(close(ra.particle_volume, rb.particle_volume, tol));
            prop_assert!((ra.clipped_volume - rb.clipped_volume).abs() <= tol * ra.particle_volume);
            prop_assert!((ra.max_solid_fraction - rb.max_solid_fraction).abs() <= tol * ra.max_solid_fraction.max(1.0), "{what}: max solid {ra:?} vs {rb:?}");
        }

        // Interpolation and forces act particle by particle: bitwise permuted.
        let alpha = &voidages[0].0.alpha;
        for sw in [false, true] {
            let ata = at_particles(&s, a, alpha, sw);
            let atb = at_particles(&s, &b, alpha, sw);
            for (i, &p) in perm.iter().enumerate() {
                prop_assert_eq!(atb.u[i], ata.u[p]);
                prop_assert_eq!(atb.alpha[i].to_bits(), ata.alpha[p].to_bits());
            }
            let fa = forces(&mut all_models(), a, &ata, 1e-3).unwrap();
            let fb = forces(&mut all_models(), &b, &atb, 1e-3).unwrap();
            for (i, &p) in perm.iter().enumerate() {
                prop_assert_eq!(fb.total[i], fa.total[p]);
                prop_assert_eq!(fb.drag[i], fa.drag[p]);
                prop_assert_eq!(fb.k[i].to_bits(), fa.k[p].to_bits());
                prop_assert_eq!(fb.explicit[i], fa.explicit[p]);
            }

            // Exchange: cell sums in another order.
            let ea = exchange(&s, a, &fa);
            let eb = exchange(&s, &b, &fb);
            for c in 0..s.mesh.n_cells() {
                prop_assert!(close(ea.ksl[c], eb.ksl[c], tol) || ea.ksl[c] == eb.ksl[c]);
                prop_assert!(close3(ea.us[c], eb.us[c], tol * (1.0 + norm(ea.us[c]))), "us[{c}]");
                let scale = norm(ea.explicit_source[c]).max(f64::MIN_POSITIVE);
                prop_assert!(close3(ea.explicit_source[c], eb.explicit_source[c], tol * scale));
            }
            prop_assert_eq!(ea.report.located, eb.report.located);
            prop_assert!(close(ea.report.total_drag_coefficient, eb.report.total_drag_coefficient, tol) || ea.report.located == 0);
        }

        // Diagnostics: a sum over the selected particles.
        let f = forces(&mut all_models(), a, &at_particles(&s, a, alpha, false), 1e-3).unwrap();
        let volumes: Vec<f64> = a.radii.iter().map(|&r| sphere_volume(r)).collect();
        let rho_p = vec![2500.0; a.len()];
        let selected: Vec<bool> = a.cells.iter().map(|&c| c >= 0).collect();
        let sa = diagnostics::sigma(&f.total, &volumes, &rho_p, 1000.0, 9.81, &selected);
        let pf: Vec<[f64; 3]> = perm.iter().map(|&p| f.total[p]).collect();
        let pv: Vec<f64> = perm.iter().map(|&p| volumes[p]).collect();
        let ps: Vec<bool> = perm.iter().map(|&p| selected[p]).collect();
        let sb = diagnostics::sigma(&pf, &pv, &rho_p, 1000.0, 9.81, &ps);
        match (sa, sb) {
            (Ok(x), Ok(y)) => prop_assert!(close(x, y, tol)),
            (Err(x), Err(y)) => prop_assert_eq!(x, y),
            (x, y) => prop_assert!(false, "{x:?} vs {y:?}"),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Invalid input
// ---------------------------------------------------------------------------------------------

/// One defect injected into a valid scene. Indices are picked among the existing entries.
#[derive(Debug, Clone)]
enum Defect {
    NanPosition(Index, usize),
    InfVelocity(Index),
    NegativeRadius(Index),
    ZeroRadiusLocated(Index),
    ZeroVolumeCell(Index),
    NegativeCellSize(Index),
    CellOutOfRange(Index, u16),
    CellBelowMinusOne(Index),
    ShortParticleSlice(usize),
    ShortMeshSlice(usize),
    BadFace(Index),
}

fn defect() -> impl Strategy<Value = Defect> {
    prop_oneof![
        (any::<Index>(), 0usize..3).prop_map(|(i, a)| Defect::NanPosition(i, a)),
        any::<Index>().prop_map(Defect::InfVelocity),
        any::<Index>().prop_map(Defect::NegativeRadius),
        any::<Index>().prop_map(Defect::ZeroRadiusLocated),
        any::<Index>().prop_map(Defect::ZeroVolumeCell),
        any::<Index>().prop_map(Defect::NegativeCellSize),
        (any::<Index>(), 0u16..1000).prop_map(|(i, o)| Defect::CellOutOfRange(i, o)),
        any::<Index>().prop_map(Defect::CellBelowMinusOne),
        (0usize..4).prop_map(Defect::ShortParticleSlice),
        (0usize..5).prop_map(Defect::ShortMeshSlice),
        any::<Index>().prop_map(Defect::BadFace),
    ]
}

/// What the defect must be reported as.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Expect {
    NonFinite,
    InvalidValue,
    InvalidCell,
    LengthMismatch,
    InvalidFace,
    /// The defect could not be placed (e.g. no particle, or a mesh without faces).
    Nothing,
}

fn kind(e: &CouplingError) -> Expect {
    match e {
        CouplingError::NonFinite { .. } => Expect::NonFinite,
        CouplingError::InvalidValue { .. } => Expect::InvalidValue,
        CouplingError::InvalidCell { .. } => Expect::InvalidCell,
        CouplingError::LengthMismatch { .. } => Expect::LengthMismatch,
        CouplingError::InvalidFace { .. } => Expect::InvalidFace,
        _ => Expect::Nothing,
    }
}

/// Applies the defect to owned copies of the scene's data.
fn inject(s: &Scene, d: &Defect) -> (BoxMesh, Cloud, Expect) {
    let mut m = s.mesh.clone();
    let mut c = s.cloud.clone();
    let n = c.len();
    let expect = match d {
        _ if n == 0
            && matches!(
                d,
                Defect::NanPosition(..)
                    | Defect::InfVelocity(_)
                    | Defect::NegativeRadius(_)
                    | Defect::ZeroRadiusLocated(_)
                    | Defect::CellOutOfRange(..)
                    | Defect::CellBelowMinusOne(_)
                    | Defect::ShortParticleSlice(_)
            ) =>
        {
            Expect::Nothing
        }
        Defect::NanPosition(i, a) => {
            c.positions[i.index(n)][*a] = f64::NAN;
            Expect::NonFinite
        }
        Defect::InfVelocity(i) => {
            c.velocities[i.index(n)][1] = f64::NEG_INFINITY;
            Expect::NonFinite
        }
        Defect::NegativeRadius(i) => {
            c.radii[i.index(n)] = -1e-3;
            Expect::InvalidValue
        }
        Defect::ZeroRadiusLocated(i) => {
            let i = i.index(n);
            c.radii[i] = 0.0;
            c.cells[i] = 0;
            Expect::InvalidValue
        }
        Defect::ZeroVolumeCell(i) => {
            let c = i.index(m.n_cells());
            m.volumes[c] = 0.0;
            Expect::InvalidValue
        }
        Defect::NegativeCellSize(i) => {
            let c = i.index(m.n_cells());
            m.sizes[c] = -1.0;
            Expect::InvalidValue
        }
        Defect::CellOutOfRange(i, o) => {
            let i = i.index(n);
            c.radii[i] = c.radii[i].max(1e-4); // an empty slot would fail on its radius first
            c.cells[i] = (m.n_cells() + usize::from(*o)) as i32;
            Expect::InvalidCell
        }
        Defect::CellBelowMinusOne(i) => {
            let i = i.index(n);
            c.radii[i] = c.radii[i].max(1e-4);
            c.cells[i] = -2;
            Expect::InvalidCell
        }
        Defect::ShortParticleSlice(w) => {
            match w {
                0 => shorten(&mut c.velocities),
                1 => shorten(&mut c.radii),
                2 => shorten(&mut c.cells),
                _ => shorten(&mut c.positions),
            }
            Expect::LengthMismatch
        }
        Defect::ShortMeshSlice(w) => {
            if m.n_faces() == 0 && *w < 3 {
                Expect::Nothing
            } else {
                match w {
                    0 => shorten(&mut m.neighbour),
                    1 => shorten(&mut m.coefficient),
                    2 => shorten(&mut m.owner),
                    3 => shorten(&mut m.sizes),
                    _ => shorten(&mut m.centres),
                }
                Expect::LengthMismatch
            }
        }
        Defect::BadFace(i) => {
            if m.n_faces() == 0 {
                Expect::Nothing
            } else {
                let f = i.index(m.n_faces());
                m.neighbour[f] = m.owner[f];
                Expect::InvalidFace
            }
        }
    };
    (m, c, expect)
}

/// Drops the last entry of one of a scene's slices (a short-slice defect).
fn shorten<T>(slice: &mut Vec<T>) {
    slice.pop();
}

/// The whole coupling step through the validating constructors, as the bridge runs it.
fn checked_step(m: &BoxMesh, c: &Cloud, s: &Scene) -> coupling_core::Result<()> {
    let particles = ParticleView::new(&c.positions, &c.velocities, &c.radii, &c.cells)?;
    let mesh = MeshView::new(&m.centres, &m.volumes)?;
    let topo = MeshTopology::new(&m.owner, &m.neighbour, &m.coefficient, &m.volumes, &m.sizes)?;
    let index = CellCentreIndex::new(&m.centres)?;
    let n = particles.len();
    let nc = mesh.n_cells();
    let (mut alpha, mut pa) = (vec![0.0; nc], vec![0.0; n]);
    CentreVoidage::new(s.alpha_min)?.compute(&particles, &mesh, &mut alpha, &mut pa)?;
    DiffusionVoidage::new(s.alpha_min, 1.0, 0.2, 1, DiffusionForm::PerClass)?
        .compute(&particles, &topo, &mut alpha, &mut pa)?;
    let u_cell = &s.u_cell[..nc.min(s.u_cell.len())];
    let mut u = vec![[0.0; 3]; n];
    cell_value_vector(particles.cells, u_cell, &mut u)?;
    SizeWeighted::interpolate_vector(&particles, &index, u_cell, &mut u)?;
    let mut alpha_p = vec![0.0; n];
    cell_value_scalar(particles.cells, &alpha, &mut alpha_p)?;
    let zero = vec![[0.0; 3]; n];
    let at = FluidAtParticles {
        velocity: &u,
        fluid_fraction: &alpha_p,
        pressure_gradient: &zero,
        fluid_acceleration: &zero,
    };
    let (mut total, mut drag, mut k, mut fe) = (
        vec![[0.0; 3]; n],
        vec![[0.0; 3]; n],
        vec![0.0; n],
        vec![[0.0; 3]; n],
    );
    compute_forces(
        &mut all_models(),
        &water(),
        &particles,
        &at,
        1e-3,
        &mut ForceOutputs {
            total: &mut total,
            drag: &mut drag,
            drag_coefficient: &mut k,
            exchange_explicit: &mut fe,
        },
    )?;
    let (mut ksl, mut us, mut ex) = (vec![0.0; nc], vec![[0.0; 3]; nc], vec![[0.0; 3]; nc]);
    exchange_fields(&particles, &mesh, &k, &fe, &mut ksl, &mut us, &mut ex)?;
    fluid_momentum_source(&mesh, &ksl, &us, u_cell, &ex)?;
    Ok(())
}

/// Every compute call on views assembled field-by-field (no constructor checks), catching
/// panics. Returns the first error, or Ok. Lengths the compute functions cannot index with are
/// sliced to a common length first, as a caller bypassing the constructors could still do.
fn unchecked_step(m: &BoxMesh, c: &Cloud, s: &Scene) -> coupling_core::Result<()> {
    let particles = ParticleView {
        positions: &c.positions,
        velocities: &c.velocities,
        radii: &c.radii,
        cells: &c.cells,
    };
    let mesh = MeshView {
        cell_centres: &m.centres,
        cell_volumes: &m.volumes,
    };
    let topo = MeshTopology {
        owner: &m.owner,
        neighbour: &m.neighbour,
        face_coefficient: &m.coefficient,
        cell_volumes: &m.volumes,
        cell_size: &m.sizes,
    };
    let n = particles.len();
    let nc = m.n_cells();
    let mut first: Option<CouplingError> = None;
    let mut note = |r: coupling_core::Result<()>| {
        if let Err(e) = r {
            first.get_or_insert(e);
        }
    };
    let (mut alpha, mut pa) = (vec![0.5; nc], vec![0.0; n]);
    note(
        CentreVoidage::new(s.alpha_min)
            .unwrap()
            .compute(&particles, &mesh, &mut alpha, &mut pa)
            .map(drop),
    );
    for form in FORMS {
        let mut alpha2 = vec![0.5; nc];
        note(
            DiffusionVoidage::new(s.alpha_min, 1.0, 0.2, 1, form)
                .unwrap()
                .compute(&particles, &topo, &mut alpha2, &mut pa)
                .map(drop),
        );
    }
    let mut u = vec![[0.0; 3]; n];
    note(cell_value_vector(particles.cells, &s.u_cell, &mut u));
    let mut alpha_p = vec![0.0; c.cells.len()];
    note(cell_value_scalar(particles.cells, &alpha, &mut alpha_p));
    if let Ok(index) = CellCentreIndex::new(&m.centres) {
        let field = vec![[1.0; 3]; index.n_cells()];
        note(SizeWeighted::interpolate_vector(
            &particles, &index, &field, &mut u,
        ));
    }
    let alpha_p = vec![0.5; n];
    let zero = vec![[0.0; 3]; n];
    let at = FluidAtParticles {
        velocity: &zero,
        fluid_fraction: &alpha_p,
        pressure_gradient: &zero,
        fluid_acceleration: &zero,
    };
    let (mut total, mut drag, mut k, mut fe) = (
        vec![[0.0; 3]; n],
        vec![[0.0; 3]; n],
        vec![0.0; n],
        vec![[0.0; 3]; n],
    );
    note(compute_forces(
        &mut all_models(),
        &water(),
        &particles,
        &at,
        1e-3,
        &mut ForceOutputs {
            total: &mut total,
            drag: &mut drag,
            drag_coefficient: &mut k,
            exchange_explicit: &mut fe,
        },
    ));
    let (mut ksl, mut us, mut ex) = (vec![0.0; nc], vec![[0.0; 3]; nc], vec![[0.0; 3]; nc]);
    let k = vec![1.0; n];
    note(exchange_fields(&particles, &mesh, &k, &zero, &mut ksl, &mut us, &mut ex).map(drop));
    match first {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

proptest! {
    #![proptest_config(config(2048))]

    /// Through the validating constructors (the bridge's path) every defect is an `Err` of the
    /// right kind; nothing panics.
    #[test]
    fn invalid_input_returns_err_never_panics(s in scene_with(30), d in defect()) {
        let (m, c, expect) = inject(&s, &d);
        let result = catch_unwind(AssertUnwindSafe(|| checked_step(&m, &c, &s)));
        let result = result.map_err(|_| TestCaseError::fail(format!("panic for {d:?}")))?;
        match (expect, result) {
            (Expect::Nothing, r) => prop_assert!(r.is_ok(), "{r:?}"),
            (e, Err(err)) => prop_assert_eq!(kind(&err), e, "{:?}: {}", d, err),
            (e, Ok(())) => prop_assert!(false, "{d:?}: expected {e:?}, got Ok"),
        }
    }

    /// Views assembled field-by-field skip the constructor checks (documented); the compute
    /// functions must still never panic, and must still reject what they re-check: lengths,
    /// host cells and the mesh topology.
    #[test]
    fn unchecked_views_never_panic(s in scene_with(30), d in defect()) {
        let (m, c, expect) = inject(&s, &d);
        let result = catch_unwind(AssertUnwindSafe(|| unchecked_step(&m, &c, &s)));
        let result = result.map_err(|_| TestCaseError::fail(format!("panic for {d:?}")))?;
        let rechecked = matches!(
            d,
            Defect::CellOutOfRange(..) | Defect::CellBelowMinusOne(_) | Defect::ShortParticleSlice(_)
                | Defect::NegativeCellSize(_) | Defect::BadFace(_)
        ) || matches!(d, Defect::ShortMeshSlice(w) if w < 4);
        if rechecked && expect != Expect::Nothing {
            prop_assert!(result.is_err(), "{d:?}: accepted by an unchecked view");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Errors from each per-step call, outputs untouched
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config(512))]

    /// A host cell out of range is reported by every call that indexes cells, and the outputs
    /// they document as untouched on error are untouched.
    #[test]
    fn out_of_range_cell_is_rejected_by_every_call(s in scene_with(30), i in any::<Index>(), over in 0i32..5) {
        prop_assume!(!s.cloud.is_empty());
        let mut c = s.cloud.clone();
        let i = i.index(c.len());
        c.radii[i] = c.radii[i].max(1e-4); // not an empty slot
        c.cells[i] = s.mesh.n_cells() as i32 + over;
        let p = c.view();
        let nc = s.mesh.n_cells();
        let n = c.len();
        let is_cell_err = |r: &coupling_core::Result<()>| matches!(r, Err(CouplingError::InvalidCell { index, .. }) if *index == i);

        let (mut alpha, mut pa) = (vec![7.0; nc], vec![7.0; n]);
        let r = CentreVoidage::new(0.3).unwrap().compute(&p, &s.mesh.view(), &mut alpha, &mut pa).map(drop);
        prop_assert!(is_cell_err(&r), "centre: {r:?}");
        prop_assert!(alpha.iter().chain(&pa).all(|&x| x == 7.0), "centre touched its outputs");
        for form in FORMS {
            let r = DiffusionVoidage::new(0.3, 1.0, 0.2, 1, form).unwrap().compute(&p, &s.mesh.topology(), &mut alpha, &mut pa).map(drop);
            prop_assert!(is_cell_err(&r), "{}: {r:?}", form.name());
        }
        let mut u = vec![[7.0; 3]; n];
        let r = cell_value_vector(&c.cells, &s.u_cell, &mut u);
        prop_assert!(is_cell_err(&r));
        prop_assert!(u.iter().flatten().all(|&x| x == 7.0));
        let mut a = vec![7.0; n];
        let r = cell_value_scalar(&c.cells, &alpha, &mut a);
        prop_assert!(is_cell_err(&r));
        prop_assert!(a.iter().all(|&x| x == 7.0));
        let index = CellCentreIndex::new(&s.mesh.centres).unwrap();
        let r = SizeWeighted::interpolate_vector(&p, &index, &s.u_cell, &mut u);
        prop_assert!(is_cell_err(&r));
        prop_assert!(u.iter().flatten().all(|&x| x == 7.0));
        let (mut ksl, mut us, mut ex) = (vec![7.0; nc], vec![[7.0; 3]; nc], vec![[7.0; 3]; nc]);
        let k = vec![1.0; n];
        let zero = vec![[0.0; 3]; n];
        let r = exchange_fields(&p, &s.mesh.view(), &k, &zero, &mut ksl, &mut us, &mut ex).map(drop);
        prop_assert!(is_cell_err(&r));
        prop_assert!(ksl.iter().chain(us.iter().flatten()).chain(ex.iter().flatten()).all(|&x| x == 7.0));
    }

    /// Output slices of the wrong length: `LengthMismatch` from every call.
    #[test]
    fn wrong_output_lengths_are_rejected(s in scene_with(30), extra in prop::bool::ANY) {
        let c = &s.cloud;
        let p = c.view();
        let nc = s.mesh.n_cells();
        let n = c.len();
        let bad = |len: usize| if extra { len + 1 } else { len.saturating_sub(1) };
        let lm = |r: coupling_core::Result<()>| matches!(r, Err(CouplingError::LengthMismatch { .. }));
        let centre_model = CentreVoidage::new(0.3).unwrap();
        prop_assert!(lm(centre_model.compute(&p, &s.mesh.view(), &mut vec![0.0; bad(nc)], &mut vec![0.0; n]).map(drop)) || bad(nc) == nc);
        if bad(n) != n {
            prop_assert!(lm(centre_model.compute(&p, &s.mesh.view(), &mut vec![0.0; nc], &mut vec![0.0; bad(n)]).map(drop)));
            prop_assert!(lm(cell_value_vector(&c.cells, &s.u_cell, &mut vec![[0.0; 3]; bad(n)])));
            let index = CellCentreIndex::new(&s.mesh.centres).unwrap();
            prop_assert!(lm(SizeWeighted::interpolate_vector(&p, &index, &s.u_cell, &mut vec![[0.0; 3]; bad(n)])));
            let k = vec![0.0; bad(n)];
            let zero = vec![[0.0; 3]; n];
            prop_assert!(lm(exchange_fields(&p, &s.mesh.view(), &k, &zero, &mut vec![0.0; nc], &mut vec![[0.0; 3]; nc], &mut vec![[0.0; 3]; nc]).map(drop)));
            let at = at_particles(&s, c, &vec![0.5; nc], false);
            let fl = FluidAtParticles { velocity: &at.u, fluid_fraction: &at.alpha, pressure_gradient: &at.grad_p, fluid_acceleration: &at.dudt };
            let (mut t, mut d, mut kk, mut e) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n], vec![0.0; bad(n)], vec![[0.0; 3]; n]);
            let mut out = ForceOutputs { total: &mut t, drag: &mut d, drag_coefficient: &mut kk, exchange_explicit: &mut e };
            let r = compute_forces(&mut all_models(), &water(), &p, &fl, 1e-3, &mut out);
            prop_assert!(lm(r));
        }
        if bad(nc) != nc {
            let index = CellCentreIndex::new(&s.mesh.centres).unwrap();
            let field = vec![[0.0; 3]; bad(nc)];
            prop_assert!(lm(SizeWeighted::interpolate_vector(&p, &index, &field, &mut vec![[0.0; 3]; n])));
            let mut model = DiffusionVoidage::new(0.3, 1.0, 0.2, 1, DiffusionForm::Paper).unwrap();
            prop_assert!(lm(model.compute(&p, &s.mesh.topology(), &mut vec![0.0; bad(nc)], &mut vec![0.0; n]).map(drop)));
            let k = vec![0.0; n];
            let zero = vec![[0.0; 3]; n];
            prop_assert!(lm(exchange_fields(&p, &s.mesh.view(), &k, &zero, &mut vec![0.0; bad(nc)], &mut vec![[0.0; 3]; nc], &mut vec![[0.0; 3]; nc]).map(drop)));
            prop_assert!(lm(fluid_momentum_source(&s.mesh.view(), &vec![0.0; nc], &vec![[0.0; 3]; nc], &vec![[0.0; 3]; bad(nc)], &vec![[0.0; 3]; nc]).map(drop)));
        }
    }
}
