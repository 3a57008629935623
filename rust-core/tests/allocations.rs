//! The per-step path allocates nothing after warm-up (issue 5 item 3).
//!
//! A counting global allocator, local to this test binary, counts allocations (and
//! reallocations) made by the current thread only, so the other tests of this binary running in
//! parallel do not disturb the count. Each per-step call is warmed up once (the models size their
//! scratch on first use), then called again on the same scene and on a second scene of the same
//! size with other particle positions, and must not allocate.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::{random_cloud, satellite_cells, BoxMesh, SplitMix64};
use coupling_core::diagnostics;
use coupling_core::fields::{
    CellAndBoundary, ConvectiveAcceleration, FaceInterpolation, TimeDerivative,
};
use coupling_core::forces::VirtualMass;
use coupling_core::interpolation::{CandidateLists, SizeWeightedStencil, PARTIAL_WIDTH};
use coupling_core::particles::sphere_volume;
use coupling_core::{
    cell_value_scalar, cell_value_vector, compute_forces, exchange_fields, fluid_momentum_source,
    CellCentreIndex, CentreVoidage, DiffusionForm, DiffusionMesh, DiffusionVoidage, DividedVoidage,
    ErgunWenYu, FluidAtParticles, FluidProperties, ForceModel, ForceOutputs, ProcessorFaces,
    SerialHalo, SizeWeighted,
};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by this thread while running `f`.
fn allocations_in<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let before = ALLOCATIONS.with(Cell::get);
    let r = f();
    (ALLOCATIONS.with(Cell::get) - before, r)
}

/// Asserts that `step` allocates nothing on its second and later calls.
fn assert_steady_state_allocation_free<R: std::fmt::Debug>(
    what: &str,
    step: impl FnMut(usize) -> R,
) {
    assert_allocation_free_after(what, 1, step);
}

/// Asserts that `step` allocates nothing after `warm` calls: kept candidate lists
/// (`CandidateLists`) found again in every call grow until their first repack, after which
/// their buffers hold every later call.
fn assert_allocation_free_after<R: std::fmt::Debug>(
    what: &str,
    warm: usize,
    mut step: impl FnMut(usize) -> R,
) {
    for call in 0..warm {
        let _warm = step(call);
    }
    for call in warm..warm + 3 {
        let (n, r) = allocations_in(|| step(call));
        assert_eq!(
            n, 0,
            "{what}: call {call} allocated {n} times (result {r:?})"
        );
    }
}

/// The counter sees this thread's allocations (guards against a test that passes because the
/// allocator is not installed).
#[test]
fn counter_sees_allocations() {
    let (n, v) = allocations_in(|| vec![1u8; 100]);
    assert!(n >= 1);
    drop(v);
}

struct Scene {
    mesh: BoxMesh,
    clouds: [common::Cloud; 2],
}

fn scene() -> Scene {
    let mesh = BoxMesh::cubic([12, 10, 8], 0.01);
    let mut rng = SplitMix64::new(42);
    // Binary mixture: every 10th particle coarse (d / h = 2), the rest fine (d / h = 0.5).
    let a = random_cloud(&mesh, 2000, 0.5, 2.0, 10, &mut rng);
    let mut b = random_cloud(&mesh, 2000, 0.5, 2.0, 10, &mut rng);
    b.cells[7] = -1; // one particle leaves this rank
    Scene {
        mesh,
        clouds: [a, b],
    }
}

#[test]
fn voidage_models_allocate_nothing_per_step() {
    let s = scene();
    let nc = s.mesh.n_cells();
    let n = s.clouds[0].len();
    let (mut alpha, mut pa) = (vec![0.0; nc], vec![0.0; n]);

    let centre = CentreVoidage::new(0.3).unwrap();
    let mesh = s.mesh.view();
    assert_steady_state_allocation_free("CentreVoidage::compute", |call| {
        let p = s.clouds[call % 2].view();
        centre.compute(&p, &mesh, &mut alpha, &mut pa).unwrap()
    });

    let divided = DividedVoidage::new(0.3).unwrap();
    let sat = [0, 1].map(|k| satellite_cells(&divided, &s.mesh, &s.clouds[k]));
    assert_steady_state_allocation_free("DividedVoidage::compute", |call| {
        let p = s.clouds[call % 2].view();
        divided
            .compute(
                &p,
                &s.mesh.volumes,
                &sat[call % 2],
                &[],
                &mut alpha,
                &mut pa,
            )
            .unwrap()
    });

    let topo = s.mesh.topology();
    for form in [
        DiffusionForm::Paper,
        DiffusionForm::Conservative,
        DiffusionForm::PerClass,
    ] {
        for steps in [1, 5] {
            let mut model = DiffusionVoidage::new(0.3, 1.0, 0.2, steps, form).unwrap();
            assert_steady_state_allocation_free(
                &format!("DiffusionVoidage::compute ({}, {steps} steps)", form.name()),
                |call| {
                    let p = s.clouds[call % 2].view();
                    let rep = model.compute(&p, &topo, &mut alpha, &mut pa).unwrap();
                    (rep.located, model.last_substeps())
                },
            );
            let mut ksl = vec![1.0; nc];
            let mut us = vec![[0.1; 3]; nc];
            assert_steady_state_allocation_free(
                &format!("DiffusionVoidage::smooth_exchange ({})", form.name()),
                |_| model.smooth_exchange(&topo, &mut ksl, &mut us).unwrap(),
            );
        }
    }
}

/// `compute_on` + `smooth_exchange_on` of `form` on `owned`, alternating between the two
/// clouds (Ksl where the particles are, as the exchange fields put it), allocate nothing once
/// both have been seen; `alpha` holds the last fluid fraction.
fn assert_diffusion_steps_allocation_free(
    what: &str,
    owned: &DiffusionMesh,
    clouds: &[common::Cloud; 2],
    form: DiffusionForm,
    alpha: &mut [f64],
) {
    let nc = owned.n_cells();
    let mut pa = vec![0.0; clouds[0].len()];
    let (mut ksl, mut us) = (vec![0.0; nc], vec![[0.0; 3]; nc]);
    let mut model = DiffusionVoidage::new(0.3, 1.0, 0.2, 1, form).unwrap();
    let mut step = |call: usize| {
        let p = clouds[call % 2].view();
        model
            .compute_on(&p, owned, &mut SerialHalo, alpha, &mut pa)
            .unwrap();
        ksl.fill(0.0);
        for &c in clouds[call % 2].cells.iter().filter(|&&c| c >= 0) {
            ksl[c as usize] = 10.0;
        }
        us.fill([0.1, 0.0, -0.2]);
        model
            .smooth_exchange_on(owned, &mut SerialHalo, &mut ksl, &mut us)
            .unwrap()
    };
    // Both clouds once, so that every buffer has grown to the larger of their needs.
    step(1);
    assert_steady_state_allocation_free(
        &format!(
            "{what}: DiffusionVoidage::compute_on + smooth_exchange_on ({})",
            form.name()
        ),
        &mut step,
    );
}

/// The solver's path: the owned mesh, with few coarse particles, so the sub-steps run in the
/// narrow band (its reach, packed face rows and seeds are rebuilt as the particles move).
#[test]
fn narrow_band_diffusion_allocates_nothing_per_step() {
    let mesh = BoxMesh::cubic([20, 20, 20], 0.01);
    let nc = mesh.n_cells();
    let mut rng = SplitMix64::new(3);
    let clouds = [0, 1].map(|_| random_cloud(&mesh, 3, 0.5, 2.0, 1, &mut rng));
    let owned = DiffusionMesh::new(&mesh.topology(), &ProcessorFaces::default()).unwrap();
    let mut alpha = vec![0.0; nc];
    for form in [DiffusionForm::Paper, DiffusionForm::Conservative] {
        assert_diffusion_steps_allocation_free("narrow band", &owned, &clouds, form, &mut alpha);
        let cells_within_reach = alpha.iter().filter(|&&a| a < 1.0).count();
        assert!(
            cells_within_reach > 50 && cells_within_reach < nc / 2,
            "{} cells reached: the band must be narrow and not empty",
            cells_within_reach
        );
    }
}

/// The whole-mesh sweeps gathered on a box's (i, j, k) grid (a dense scene: every cell within
/// reach), serial and as a rank with processor faces, allocate nothing once warm.
#[test]
fn grid_diffusion_allocates_nothing_per_step() {
    let s = scene();
    let nc = s.mesh.n_cells();
    let processor_cells: Vec<i32> = (0..nc as i32).filter(|c| c % 12 == 11).collect();
    let processor_coefficient = vec![0.01; processor_cells.len()];
    let decomposed = ProcessorFaces {
        cells: &processor_cells,
        coefficient: &processor_coefficient,
    };
    let mut alpha = vec![0.0; nc];
    for processor in [ProcessorFaces::default(), decomposed] {
        let owned = DiffusionMesh::new(&s.mesh.topology(), &processor).unwrap();
        assert_eq!(owned.grid_extents(), Some([12, 10, 8]));
        let what = format!("grid, {} processor faces", processor.len());
        for form in [DiffusionForm::Paper, DiffusionForm::Conservative] {
            assert_diffusion_steps_allocation_free(&what, &owned, &s.clouds, form, &mut alpha);
        }
    }
}

#[test]
fn interpolation_forces_exchange_and_diagnostics_allocate_nothing_per_step() {
    let s = scene();
    let nc = s.mesh.n_cells();
    let n = s.clouds[0].len();
    let mut rng = SplitMix64::new(7);
    let u_cell: Vec<[f64; 3]> = (0..nc).map(|_| rng.vec3(-1.0, 1.0)).collect();
    let alpha_cell: Vec<f64> = (0..nc).map(|_| rng.range(0.4, 1.0)).collect();
    let grad_p_cell: Vec<[f64; 3]> = (0..nc).map(|_| rng.vec3(-100.0, 100.0)).collect();
    let dudt_cell: Vec<[f64; 3]> = (0..nc).map(|_| rng.vec3(-1.0, 1.0)).collect();
    let index = CellCentreIndex::new(&s.mesh.centres).unwrap();

    // Du/Dt on the cells (virtual mass): the operator is built once per mesh.
    let weights = vec![0.5; s.mesh.n_faces()];
    let phi: Vec<f64> = (0..s.mesh.n_faces())
        .map(|_| rng.range(-1e-4, 1e-4))
        .collect();
    let convective = ConvectiveAcceleration::new(&FaceInterpolation {
        owner: &s.mesh.owner,
        neighbour: &s.mesh.neighbour,
        weights: &weights,
        boundary_cells: &[],
        boundary_weights: &[],
        cell_volumes: &s.mesh.volumes,
    })
    .unwrap();
    let mut dudt_field = vec![[0.0; 3]; nc];
    assert_steady_state_allocation_free("ConvectiveAcceleration::compute", |call| {
        convective
            .compute(
                CellAndBoundary {
                    cells: &phi,
                    boundary: &[],
                },
                CellAndBoundary {
                    cells: &alpha_cell,
                    boundary: &[],
                },
                CellAndBoundary {
                    cells: &u_cell,
                    boundary: &[],
                },
                TimeDerivative::Euler {
                    old_velocity: &dudt_cell,
                    inverse_time_step: 1e3 * call as f64,
                },
                &mut dudt_field,
            )
            .unwrap()
    });

    let mut u = vec![[0.0; 3]; n];
    let mut alpha = vec![0.0; n];
    let mut grad_p = vec![[0.0; 3]; n];
    let mut dudt = vec![[0.0; 3]; n];
    assert_steady_state_allocation_free("cell_value_vector", |call| {
        cell_value_vector(&s.clouds[call % 2].cells, &u_cell, &mut u).unwrap()
    });
    assert_steady_state_allocation_free("cell_value_scalar", |call| {
        cell_value_scalar(&s.clouds[call % 2].cells, &alpha_cell, &mut alpha).unwrap()
    });
    assert_steady_state_allocation_free("SizeWeighted::interpolate_vector", |call| {
        let p = s.clouds[call % 2].view();
        SizeWeighted::interpolate_vector(&p, &index, &u_cell, &mut u).unwrap()
    });
    let (mut u2, mut u3) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
    assert_steady_state_allocation_free("SizeWeighted::interpolate_vectors", |call| {
        let p = s.clouds[call % 2].view();
        let fields = [u_cell.as_slice(), &grad_p_cell, &dudt_cell];
        let mut outs = [u.as_mut_slice(), &mut u2, &mut u3];
        SizeWeighted::interpolate_vectors(&p, &index, &fields, &mut outs).unwrap()
    });
    // The candidates kept between calls, every list found again as the clouds alternate.
    let mut candidates = CandidateLists::new();
    assert_allocation_free_after("SizeWeighted::interpolate_vectors_with", 40, |call| {
        let p = s.clouds[call % 2].view();
        let fields = [u_cell.as_slice(), &grad_p_cell, &dudt_cell];
        let mut outs = [u.as_mut_slice(), &mut u2, &mut u3];
        SizeWeighted::interpolate_vectors_with(&mut candidates, &p, &index, &fields, &mut outs)
            .unwrap();
        candidates.finds()
    });
    assert_steady_state_allocation_free("SizeWeighted::interpolate_scalar", |call| {
        let p = s.clouds[call % 2].view();
        SizeWeighted::interpolate_scalar(&p, &index, &alpha_cell, &mut alpha).unwrap()
    });
    // The stencil kept between fields and rebuilt when the particles move (the clouds
    // alternate): neither allocates once its buffers have grown.
    let mut stencil = SizeWeightedStencil::new();
    let mut partial = vec![[0.0; PARTIAL_WIDTH]; n];
    assert_allocation_free_after("SizeWeightedStencil::partial_sums_vector", 40, |call| {
        let p = s.clouds[(call / 2) % 2].view();
        let field = if call % 2 == 0 { &u_cell } else { &grad_p_cell };
        stencil
            .partial_sums_vector(&p, &index, field, &mut partial)
            .unwrap();
        stencil.searches()
    });
    let mut weights = Vec::with_capacity(64);
    assert_steady_state_allocation_free("SizeWeighted::weights (reused Vec)", |call| {
        SizeWeighted::weights(&index, s.clouds[0].positions[call], 0.01, &mut weights).unwrap();
        weights.len()
    });

    // Inputs for the forces: cloud 0 by cell value; after the loop the buffers hold cloud 1's.
    let p0 = s.clouds[0].view();
    cell_value_vector(p0.cells, &u_cell, &mut u).unwrap();
    cell_value_scalar(p0.cells, &alpha_cell, &mut alpha).unwrap();
    cell_value_vector(p0.cells, &grad_p_cell, &mut grad_p).unwrap();
    cell_value_vector(p0.cells, &dudt_cell, &mut dudt).unwrap();
    let fluid = FluidProperties::new(1000.0, 1e-6).unwrap();
    let mut models = vec![
        ForceModel::ErgunWenYuDrag(ErgunWenYu::default()),
        ForceModel::PressureGradient,
        ForceModel::Archimedes {
            gravity: [0.0, 0.0, -9.81],
        },
        ForceModel::VirtualMass(VirtualMass::default()),
    ];
    let (mut total, mut drag, mut k, mut fe) = (
        vec![[0.0; 3]; n],
        vec![[0.0; 3]; n],
        vec![0.0; n],
        vec![[0.0; 3]; n],
    );
    let at = FluidAtParticles {
        velocity: &u,
        fluid_fraction: &alpha,
        pressure_gradient: &grad_p,
        fluid_acceleration: &dudt,
    };
    assert_steady_state_allocation_free("compute_forces (all four models)", |call| {
        let mut out = ForceOutputs {
            total: &mut total,
            drag: &mut drag,
            drag_coefficient: &mut k,
            exchange_explicit: &mut fe,
        };
        compute_forces(
            &mut models,
            &fluid,
            &s.clouds[call % 2].view(),
            &at,
            1e-3,
            &mut out,
        )
        .unwrap()
    });

    let mesh = s.mesh.view();
    let (mut ksl, mut us, mut ex) = (vec![0.0; nc], vec![[0.0; 3]; nc], vec![[0.0; 3]; nc]);
    assert_steady_state_allocation_free("exchange_fields", |call| {
        let p = s.clouds[call % 2].view();
        exchange_fields(&p, &mesh, &k, &fe, &mut ksl, &mut us, &mut ex).unwrap()
    });
    assert_steady_state_allocation_free("fluid_momentum_source", |_| {
        fluid_momentum_source(&mesh, &ksl, &us, &u_cell, &ex).unwrap()
    });

    let volumes: Vec<f64> = s.clouds[0]
        .radii
        .iter()
        .map(|&r| sphere_volume(r))
        .collect();
    let rho_p = vec![2500.0; n];
    let selected: Vec<bool> = (0..n).map(|i| i % 10 == 0).collect();
    assert_steady_state_allocation_free("diagnostics::sigma", |_| {
        diagnostics::sigma(&total, &volumes, &rho_p, 1000.0, 9.81, &selected).unwrap()
    });
}
