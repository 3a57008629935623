//! Regression tests named after the bug they pin, found by `tests/properties.rs` and the fuzz
//! target. Each is `#[ignore]`d until `src/` is fixed (the tests are owned here, the code is not);
//! run them with `cargo test --release -p coupling-core --test regressions -- --ignored`.

mod common;

use std::sync::mpsc;
use std::time::Duration;

use common::{BoxMesh, Cloud};
use coupling_core::{
    exchange_fields, CellCentreIndex, CentreVoidage, DiffusionForm, DiffusionVoidage, MeshView,
    ParticleView, SizeWeighted,
};

/// `perClass` groups diameters within 1e-6 (relative) of the *first* member of a class
/// (`CLASS_TOLERANCE`, classes in order of first appearance). Three diameters d, d (1 + 0.8e-6),
/// d (1 + 1.6e-6) form two classes in one order and one class in another, so tau, the Gamma
/// regions and alpha_f depend on the particle order (by ~1e-7 here). LIGGGHTS' tag order makes
/// this deterministic in one run, but a decomposition or insertion order change moves alpha_f.
/// Fix idea: sort the diameters before grouping, or class by a fixed grid in log d.
#[test]
fn per_class_size_classes_depend_on_particle_order() {
    let m = BoxMesh::cubic([9, 9, 9], 0.01);
    let d = 0.012;
    let diameters = [d, d * (1.0 + 0.8e-6), d * (1.0 + 1.6e-6)];
    let places = [[2, 4, 4], [4, 4, 4], [6, 4, 4]];
    let mut cloud = Cloud::default();
    for (dp, ijk) in diameters.iter().zip(places) {
        let c = m.cell(ijk[0], ijk[1], ijk[2]);
        cloud.push(m.centres[c], [0.0; 3], 0.5 * dp, c as i32);
    }
    let run = |cloud: &Cloud| {
        let mut model = DiffusionVoidage::new(0.3, 1.0, 0.2, 1, DiffusionForm::PerClass).unwrap();
        let mut alpha = vec![0.0; m.n_cells()];
        let mut pa = vec![0.0; cloud.len()];
        model
            .compute(&cloud.view(), &m.topology(), &mut alpha, &mut pa)
            .unwrap();
        (alpha, model.last_tau())
    };
    let (a, tau_a) = run(&cloud);
    let (b, tau_b) = run(&cloud.permuted(&[1, 0, 2]));
    let diff = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(
        diff <= 1e-12 && tau_a == tau_b,
        "alpha differs by {diff:e} (tau {tau_a:e} vs {tau_b:e}) after swapping two particles"
    );
}

/// `CellCentreIndex::new` grows the bucket edge by 1.25 until the bucket count is small
/// enough; when the centres' extent overflows to +inf (coordinates of about +-1e308, finite and
/// accepted by the finiteness check), the bucket count is never small enough and the loop
/// never ends: the solver hangs instead of getting an error. Fix idea: reject a non-finite
/// extent (or an extent above ~1e300) with `CouplingError::OutOfRange`.
#[test]
fn cell_centre_index_new_hangs_when_centres_span_more_than_f64_max() {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let centres = [[-1e308, 0.0, 0.0], [1e308, 0.0, 0.0]];
        let result = CellCentreIndex::new(&centres).map(|index| index.n_cells());
        tx.send(result).ok();
    });
    // The spinning thread is left behind on failure; the test process ends with the test.
    let result = rx.recv_timeout(Duration::from_secs(10));
    assert!(
        result.is_ok(),
        "CellCentreIndex::new did not return within 10 s"
    );
}

/// `MeshView`'s fields are public and the compute functions only re-check its lengths, so a view
/// built field-by-field with a zero cell volume gives `Ok` with alpha_f = NaN (0 / 0 in an empty
/// cell) and a NaN `clipped_volume` (in an occupied one), instead of the
/// `CouplingError::InvalidValue` that `MeshView::new` returns. `MeshTopology` re-validates on
/// every call for the same reason; `MeshView` could too (O(n_cells), cheaper than the PCM pass),
/// or its fields could be made private.
#[test]
fn unchecked_mesh_view_with_zero_volume_cell_gives_nan_fluid_fraction() {
    let centres = [[0.0; 3], [1.0, 0.0, 0.0]];
    let volumes = [1.0, 0.0];
    let mesh = MeshView {
        cell_centres: &centres,
        cell_volumes: &volumes,
    };
    let x = [[0.0; 3]];
    let particles = ParticleView::new(&x, &x, &[0.1], &[0]).unwrap();
    let mut alpha = [0.5; 2];
    let mut pa = [0.5];
    let result = CentreVoidage::new(0.3)
        .unwrap()
        .compute(&particles, &mesh, &mut alpha, &mut pa);
    assert!(
        result.is_err(),
        "zero cell volume accepted: {result:?}, alpha = {alpha:?}"
    );
}

/// `exchange_fields` checks its inputs but not its outputs: with a valid (tiny, positive) cell
/// volume and a valid drag coefficient, Ksl = k / V_c overflows and the call returns `Ok` with
/// Ksl = +inf and explicit_source = -inf, which the fluid solver then ingests.
/// `compute_forces` returns `CouplingError::NonFinite` in the analogous case. Fix idea: check
/// the per-cell results (as `fluid_momentum_source` does) and return `NonFinite`.
#[test]
fn exchange_fields_returns_ok_with_infinite_ksl_when_k_over_volume_overflows() {
    let centres = [[0.0; 3]];
    let mesh = MeshView::new(&centres, &[1e-300]).unwrap();
    let x = [[0.0; 3]];
    let v = [[1.0, 0.0, 0.0]];
    let particles = ParticleView::new(&x, &v, &[1e-3], &[0]).unwrap();
    let (mut ksl, mut us, mut ex) = ([0.0], [[0.0; 3]], [[0.0; 3]]);
    let result = exchange_fields(
        &particles,
        &mesh,
        &[1e10],
        &[[1e10, 0.0, 0.0]],
        &mut ksl,
        &mut us,
        &mut ex,
    );
    let finite = ksl[0].is_finite() && ex[0].iter().all(|c| c.is_finite());
    assert!(
        result.is_err() || finite,
        "Ok with Ksl = {ksl:?}, explicit_source = {ex:?}"
    );
}

/// `DiffusionVoidage::compute` returns `Ok` with alpha_f = NaN, for every form, when the PCM
/// solid fraction of a cell is infinite (a particle volume or V_p / V_c that overflows) while
/// another particle is coarse: the diffusion flux computes inf - inf = NaN, and the bounding
/// maps NaN to NaN (no comparison with alpha_min holds). `centre` bounds the same cell to
/// alpha_min. Reached here with a particle of radius 1e103 m that is not coarse because its cell
/// size is given as 1e110 m (`cell_size` is documented as V_c^(1/3) but not checked against the
/// volume). Found by the fuzz target. Fix idea: reject a non-finite PCM solid fraction with
/// `CouplingError::NonFinite` before diffusing, and make the bounding send NaN to an error.
#[test]
fn diffusion_returns_nan_fluid_fraction_when_a_solid_fraction_overflows() {
    let mut m = BoxMesh::cubic([3, 1, 1], 0.01);
    m.sizes[2] = 1e110;
    let mut cloud = Cloud::default();
    cloud.push(m.centres[0], [0.0; 3], 0.005, 0); // coarse: d / h = 1
    cloud.push(m.centres[2], [0.0; 3], 1e103, 2); // volume overflows, not coarse
    for form in [
        DiffusionForm::Paper,
        DiffusionForm::Conservative,
        DiffusionForm::PerClass,
    ] {
        let mut model = DiffusionVoidage::new(0.3, 1.0, 0.2, 1, form).unwrap();
        let mut alpha = vec![0.0; 3];
        let mut pa = vec![0.0; 2];
        let result = model.compute(&cloud.view(), &m.topology(), &mut alpha, &mut pa);
        assert!(
            result.is_err() || alpha.iter().all(|a| (0.3..=1.0).contains(a)),
            "{}: {result:?}, alpha = {alpha:?}",
            form.name()
        );
    }
}

/// `SizeWeighted::weights` returns `Ok` with NaN weights for a radius above ~1.3e154 m: r^2
/// and |x - x_c|^2 overflow to inf, every centre counts as inside with d = sqrt(inf) = inf,
/// w = 1 / d = 0, and the normalisation is 0 / 0. (The interpolation itself falls back to the
/// host cell when the weight sum is 0, so only the diagnostic is affected.) Absurd size, but
/// finite and accepted. Found by the fuzz target. Fix idea: compute the distance with
/// `hypot`-style scaling, or reject radii whose square overflows.
#[test]
fn size_weighted_weights_are_nan_when_the_radius_squared_overflows() {
    let centres = [[0.0; 3], [1.0, 0.0, 0.0]];
    let index = CellCentreIndex::new(&centres).unwrap();
    let mut w = Vec::new();
    SizeWeighted::weights(&index, [1e300, 0.0, 0.0], 1e300, &mut w).unwrap();
    let sum: f64 = w.iter().map(|p| p.1).sum();
    assert!((sum - 1.0).abs() < 1e-12, "weights {w:?}");
}

/// `DiffusionVoidage::smooth_exchange` returns `Ok` with Ksl = -inf when the (finite) Ksl
/// field is near the top of the f64 range (here 0.9 f64::MAX in two cells around an empty one):
/// the sum of the face fluxes into the middle cell overflows.
/// Same family as `exchange_fields_returns_ok_with_infinite_ksl_when_k_over_volume_overflows`:
/// the smoothing checks its inputs, not its results. Found by the fuzz target.
#[test]
fn smooth_exchange_returns_ok_with_non_finite_ksl_near_overflow() {
    let m = BoxMesh::cubic([5, 1, 1], 1.0);
    let mut cloud = Cloud::default();
    cloud.push(m.centres[2], [0.0; 3], 0.5, 2);
    let mut model = DiffusionVoidage::new(0.3, 2.0, 0.2, 1, DiffusionForm::Conservative).unwrap();
    let mut alpha = vec![0.0; 5];
    let mut pa = vec![0.0; 1];
    model
        .compute(&cloud.view(), &m.topology(), &mut alpha, &mut pa)
        .unwrap();
    let mut ksl = vec![0.0, 0.9 * f64::MAX, 0.0, 0.9 * f64::MAX, 0.0];
    let mut us = vec![[0.0; 3]; 5];
    let result = model.smooth_exchange(&m.topology(), &mut ksl, &mut us);
    assert!(
        result.is_err() || ksl.iter().all(|k| k.is_finite() && *k >= 0.0),
        "{result:?}, Ksl = {ksl:?}"
    );
}
