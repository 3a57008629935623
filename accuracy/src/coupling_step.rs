//! The cost of a whole coupling step in the Rust core, stage by stage: what a voidage model
//! costs once the rest of the step is counted. Per step the coupled solver runs, after it has
//! located the particles, the voidage model, the interpolation of U and grad p to the
//! particles, the force models (drag and pressure gradient here) and the momentum-exchange
//! fields (Ksl, Us); the solver's own field work and the hand-over to LIGGGHTS come on top and
//! are the same for every model.

use std::time::Instant;

use coupling_core::interpolation::CandidateLists;
use coupling_core::voidage::SerialHalo;
use coupling_core::{
    cell_value_vector, compute_forces, exchange_fields, CellCentreIndex, CentreVoidage,
    DiffusionVoidage, ErgunWenYu, FluidAtParticles, FluidProperties, ForceModel, ForceOutputs,
    MeshView, ParticleView, Result, SizeWeighted,
};

use crate::mesh::BoxMesh;

/// One pipeline's best time per stage over the repetitions, us.
#[derive(Debug, Clone)]
pub struct StepCost {
    /// Voidage model + interpolation, as a user selects them.
    pub label: String,
    pub voidage_us: f64,
    pub interpolation_us: f64,
    pub forces_us: f64,
    pub exchange_us: f64,
}

impl StepCost {
    /// The whole step, us.
    pub fn total_us(&self) -> f64 {
        self.voidage_us + self.interpolation_us + self.forces_us + self.exchange_us
    }
}

/// How the fluid values reach the particles.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Interpolation {
    CellValue,
    /// Each step's search done anew.
    SizeWeighted,
    /// Each particle's candidate centres kept between steps ([`CandidateLists`]), timed over
    /// [`FRAMES`] steps of moving particles.
    SizeWeightedKept,
}

/// Particle travel per coupling step for the kept-candidates pipeline, in cells: about what
/// the tutorials' coarse particles move (the binary case's CFD step of 5e-4 s at 0.5-1 m/s
/// is 0.04-0.08 cells of 6.7 mm).
pub const TRAVEL_PER_STEP: f64 = 0.05;

/// Steps in the kept-candidates pipeline's cycle of positions (out and back).
pub const FRAMES: usize = 40;

/// The five pipelines: `centre` + cellValue (stock CFDEM, with `diffusion`'s alphaMin),
/// `diffusion` + cellValue, `diffusion` + sizeWeighted (the paper's pair) searched anew, the
/// same with the candidates kept between steps (the coupled solver's way; each of its stages is
/// the mean step of a cycle of [`FRAMES`] whole steps in which every particle moves
/// [`TRAVEL_PER_STEP`] cells a step, out and back, so that the lists found again as particles
/// leave their skin are counted), and `diffusion` + cellValue with the exchange fields
/// smoothed too (`smoothExchange yes`, the default: Ksl and Ksl Us diffused like the voidage,
/// timed with the exchange stage), each `reps` times, interleaved so that all see the same
/// spells of the host; best time per stage.
pub fn measure(
    mesh: &BoxMesh,
    particles: &ParticleView,
    diffusion: &DiffusionVoidage,
    reps: usize,
) -> Result<Vec<StepCost>> {
    let n_cells = mesh.n_cells();
    let n = particles.len();
    let dmesh = mesh.diffusion_mesh()?;
    let view = MeshView::new(&mesh.centres, &mesh.volumes)?;
    let index = CellCentreIndex::new(&mesh.centres)?;
    let fluid = FluidProperties::new(1000.0, 1e-6)?;
    // A sheared upward flow and a uniform pressure gradient: smooth, non-trivial values.
    let height = mesh.n as f64 * mesh.h;
    let u: Vec<[f64; 3]> = mesh
        .centres
        .iter()
        .map(|x| [0.05 * x[2] / height, 0.0, 0.2 + 0.1 * x[0] / height])
        .collect();
    let grad_p = vec![[0.0, 0.0, -2000.0]; n_cells];

    let centre = CentreVoidage::new(diffusion.alpha_min())?;
    let mut diffusion: [DiffusionVoidage; 4] = std::array::from_fn(|_| diffusion.clone());
    let pipelines = [
        ("centre + cellValue", Interpolation::CellValue),
        ("diffusion + cellValue", Interpolation::CellValue),
        ("diffusion + sizeWeighted", Interpolation::SizeWeighted),
        (
            "diffusion + sizeWeighted, candidates kept",
            Interpolation::SizeWeightedKept,
        ),
        (
            "diffusion + cellValue + smoothExchange",
            Interpolation::CellValue,
        ),
    ];
    let smooth_exchange = |p: usize| p == 4;
    let mut alpha = vec![0.0; n_cells];
    let mut alpha_p = vec![0.0; n];
    let (mut u_p, mut grad_p_p) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
    let (mut total, mut drag, mut k, mut explicit) = (
        vec![[0.0; 3]; n],
        vec![[0.0; 3]; n],
        vec![0.0; n],
        vec![[0.0; 3]; n],
    );
    let (mut ksl, mut us, mut source) = (
        vec![0.0; n_cells],
        vec![[0.0; 3]; n_cells],
        vec![[0.0; 3]; n_cells],
    );
    let mut models = [
        ForceModel::ErgunWenYuDrag(ErgunWenYu::default()),
        ForceModel::PressureGradient,
    ];
    // The moving particles of the kept-candidates pipeline: the scene's, each moving along a
    // direction of its own, host cells located.
    let frames = moving_frames(mesh, particles, TRAVEL_PER_STEP * mesh.h);
    let frame_views = frames
        .iter()
        .map(|(x, cells)| ParticleView::new(x, x, particles.radii, cells))
        .collect::<Result<Vec<_>>>()?;
    let mut candidates = CandidateLists::new();
    let mut best = [[f64::INFINITY; 4]; 5];
    for _ in 0..reps {
        for (p, &(_, interpolation)) in pipelines.iter().enumerate() {
            // The kept-candidates pipeline runs a cycle of moving steps, the others the scene.
            let steps = if interpolation == Interpolation::SizeWeightedKept {
                &frame_views[..]
            } else {
                std::slice::from_ref(particles)
            };
            let mut sums = [std::time::Duration::ZERO; 4];
            for particles in steps {
                let t0 = Instant::now();
                if p == 0 {
                    centre.compute(particles, &view, &mut alpha, &mut alpha_p)?;
                } else {
                    diffusion[p - 1].compute_on(
                        particles,
                        &dmesh,
                        &mut SerialHalo,
                        &mut alpha,
                        &mut alpha_p,
                    )?;
                }
                let t1 = Instant::now();
                match interpolation {
                    Interpolation::CellValue => {
                        cell_value_vector(particles.cells, &u, &mut u_p)?;
                        cell_value_vector(particles.cells, &grad_p, &mut grad_p_p)?;
                    }
                    Interpolation::SizeWeighted => SizeWeighted::interpolate_vectors(
                        particles,
                        &index,
                        &[&u, &grad_p],
                        &mut [&mut u_p, &mut grad_p_p],
                    )?,
                    Interpolation::SizeWeightedKept => SizeWeighted::interpolate_vectors_with(
                        &mut candidates,
                        particles,
                        &index,
                        &[&u, &grad_p],
                        &mut [&mut u_p, &mut grad_p_p],
                    )?,
                }
                let t2 = Instant::now();
                let at = FluidAtParticles {
                    velocity: &u_p,
                    fluid_fraction: &alpha_p,
                    pressure_gradient: &grad_p_p,
                    fluid_acceleration: &[],
                };
                let mut out = ForceOutputs {
                    total: &mut total,
                    drag: &mut drag,
                    drag_coefficient: &mut k,
                    exchange_explicit: &mut explicit,
                };
                compute_forces(&mut models, &fluid, particles, &at, 1e-4, &mut out)?;
                let t3 = Instant::now();
                exchange_fields(
                    particles,
                    &view,
                    &k,
                    &explicit,
                    &mut ksl,
                    &mut us,
                    &mut source,
                )?;
                if smooth_exchange(p) {
                    diffusion[p - 1].smooth_exchange_on(
                        &dmesh,
                        &mut SerialHalo,
                        &mut ksl,
                        &mut us,
                    )?;
                }
                let t4 = Instant::now();
                for (sum, t) in sums.iter_mut().zip([t1 - t0, t2 - t1, t3 - t2, t4 - t3]) {
                    *sum += t;
                }
            }
            for (b, t) in best[p].iter_mut().zip(sums) {
                *b = b.min(t.as_secs_f64() * 1e6 / steps.len() as f64);
            }
        }
    }
    Ok(pipelines
        .iter()
        .zip(best)
        .map(|(&(label, _), [v, i, f, e])| StepCost {
            label: label.to_string(),
            voidage_us: v,
            interpolation_us: i,
            forces_us: f,
            exchange_us: e,
        })
        .collect())
}

/// [`FRAMES`] positions of `particles` (with their host cells): each moves `step` (m) a step
/// along a direction of its own, out for half the cycle and back for the other half (no jump
/// when the cycle repeats), kept inside the box.
fn moving_frames(
    mesh: &BoxMesh,
    particles: &ParticleView,
    step: f64,
) -> Vec<(Vec<[f64; 3]>, Vec<i32>)> {
    let edge = mesh.n as f64 * mesh.h;
    // Fixed directions from a golden-ratio spiral (deterministic, spread over the sphere).
    let n = particles.len().max(1);
    let directions: Vec<[f64; 3]> = (0..particles.len())
        .map(|i| {
            let z = 1.0 - (2 * i + 1) as f64 / n as f64;
            let ring = (1.0 - z * z).sqrt();
            let angle = i as f64 * std::f64::consts::PI * (3.0 - 5f64.sqrt());
            [ring * angle.cos(), ring * angle.sin(), z]
        })
        .collect();
    (0..FRAMES)
        .map(|t| {
            let out = t.min(FRAMES - t) as f64 * step;
            let positions: Vec<[f64; 3]> = particles
                .positions
                .iter()
                .zip(&directions)
                .map(|(x, d)| {
                    [0, 1, 2].map(|a| (x[a] + out * d[a]).clamp(0.0, edge * (1.0 - 1e-12)))
                })
                .collect();
            let cells = positions.iter().map(|&x| mesh.cell_of(x) as i32).collect();
            (positions, cells)
        })
        .collect()
}
