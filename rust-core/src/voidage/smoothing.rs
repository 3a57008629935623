//! Finite-volume pseudo-time diffusion of a cell field on the internal faces of a mesh
//! (the operator behind paper eq 13-15), shared by [`DiffusionVoidage`](super::DiffusionVoidage)
//! and by callers that smooth exchange fields with it.

use super::bounding::{fold_in_lanes, smaller};
use super::halo::{CellFaces, Halo, ProcessorFaces, SerialHalo};
use super::responses::{self, Operator, UnitResponses};
use super::tensor_grid::GridScratch;
use crate::error::{check_finite, check_len, CouplingError, Result};
use crate::mesh::check_positive;

/// Fraction of the explicit stability limit used per sub-step.
pub const STABILITY_SAFETY: f64 = 0.9;

/// The conductances are updated cell by cell when fewer than 1 / `INCREMENTAL_FRACTION` of the
/// cells changed Gamma (each costs about its neighbours' face rows), else redone in one pass.
const INCREMENTAL_FRACTION: usize = 16;

/// Largest number of explicit sub-steps one smoothing call may take.
pub const MAX_SUBSTEPS: usize = 10_000;

/// Face connectivity and geometry of this rank's mesh, for diffusion models.
///
/// Only internal faces are listed; boundary faces (walls, inlets, processor patches) carry no
/// flux, so the diffusion conserves the volume integral of the field on this rank exactly.
#[derive(Debug, Clone, Copy)]
pub struct MeshTopology<'a> {
    /// Owner cell of each internal face.
    pub owner: &'a [i32],
    /// Neighbour cell of each internal face.
    pub neighbour: &'a [i32],
    /// |S_f| / |d_PN| of each internal face, m (face area over owner-neighbour centre distance).
    pub face_coefficient: &'a [f64],
    /// Cell volumes V_c, m^3.
    pub cell_volumes: &'a [f64],
    /// Cell size h_c = V_c^(1/3), m.
    pub cell_size: &'a [f64],
}

impl<'a> MeshTopology<'a> {
    /// Validates and wraps the topology slices.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`], [`CouplingError::InvalidFace`] (owner/neighbour outside
    /// the mesh or equal), [`CouplingError::NonFinite`] / [`CouplingError::InvalidValue`] for
    /// face coefficients `< 0`, volumes or sizes `<= 0`.
    pub fn new(
        owner: &'a [i32],
        neighbour: &'a [i32],
        face_coefficient: &'a [f64],
        cell_volumes: &'a [f64],
        cell_size: &'a [f64],
    ) -> Result<Self> {
        let topology = Self {
            owner,
            neighbour,
            face_coefficient,
            cell_volumes,
            cell_size,
        };
        topology.validate()?;
        Ok(topology)
    }

    /// Number of cells.
    #[must_use]
    pub fn n_cells(&self) -> usize {
        self.cell_volumes.len()
    }

    /// Number of internal faces.
    #[must_use]
    pub fn n_faces(&self) -> usize {
        self.owner.len()
    }

    /// Full check (O(faces + cells)); also run by every compute call so that a topology built
    /// field-by-field cannot index out of bounds.
    pub(crate) fn validate(&self) -> Result<()> {
        let n_faces = self.owner.len();
        let n_cells = self.cell_volumes.len();
        check_len("neighbour", n_faces, self.neighbour.len())?;
        check_len("face_coefficient", n_faces, self.face_coefficient.len())?;
        check_len("cell_size", n_cells, self.cell_size.len())?;
        check_positive("cell_volumes", self.cell_volumes)?;
        check_positive("cell_size", self.cell_size)?;
        check_finite("face_coefficient", self.face_coefficient)?;
        if let Some(index) = self.face_coefficient.iter().position(|&c| c < 0.0) {
            return Err(CouplingError::InvalidValue {
                what: "face_coefficient",
                index,
                value: self.face_coefficient[index],
                valid: "[0, inf) m",
            });
        }
        for face in 0..n_faces {
            let (o, n) = (self.owner[face], self.neighbour[face]);
            let inside = |c: i32| usize::try_from(c).is_ok_and(|c| c < n_cells);
            if !inside(o) || !inside(n) || o == n {
                return Err(CouplingError::InvalidFace {
                    face,
                    owner: i64::from(o),
                    neighbour: i64::from(n),
                    n_cells,
                });
            }
        }
        Ok(())
    }

    /// Owner and neighbour of face `f` as indices (valid after [`MeshTopology::validate`]).
    #[inline]
    fn cells_of(&self, f: usize) -> (usize, usize) {
        (self.owner[f] as usize, self.neighbour[f] as usize)
    }
}

/// The diffusion operator and how it is applied.
///
/// Symbols: a the diffused field (a per-volume quantity, e.g. the solid fraction 1 - alpha_f),
/// Gamma the dimensionless diffusivity per cell, tau the pseudo-time (m^2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiffusionForm {
    /// `paper`: d a / d tau = laplacian(Gamma a), as printed in eq 13. With a jump in Gamma it
    /// drives Gamma a towards uniform, so a piles up where Gamma is small (steady state
    /// a_1 / a_2 = Gamma_2 / Gamma_1 across the jump). Face flux c_f (Gamma_N a_N - Gamma_P a_P).
    Paper,
    /// `conservative`: d a / d tau = div(Gamma grad a), with the harmonic mean of Gamma on each
    /// face; a uniform field stays uniform whatever Gamma is. Face flux c_f Gamma_f (a_N - a_P).
    Conservative,
    /// `perClass`: the particles are grouped into size classes by diameter and each coarse class
    /// is diffused separately with the `conservative` operator, its own Gamma region and its own
    /// bandwidth b = bandwidth * d_class; classes below the size-ratio threshold stay PCM; the
    /// class fields are then summed. Where an operator is needed outside the voidage model
    /// (smoothing other fields) this form uses `conservative`.
    PerClass,
}

impl DiffusionForm {
    /// Dictionary names, in the order of the variants.
    pub const VALID_NAMES: &'static [&'static str] = &["paper", "conservative", "perClass"];

    /// Parses the `diffusionForm` keyword.
    ///
    /// # Errors
    /// [`CouplingError::UnknownModel`] (family `diffusionForm`) with the valid names.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "paper" => Ok(Self::Paper),
            "conservative" => Ok(Self::Conservative),
            "perClass" => Ok(Self::PerClass),
            _ => Err(CouplingError::unknown_model(
                "diffusionForm",
                name,
                Self::VALID_NAMES,
            )),
        }
    }

    /// Dictionary name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Paper => Self::VALID_NAMES[0],
            Self::Conservative => Self::VALID_NAMES[1],
            Self::PerClass => Self::VALID_NAMES[2],
        }
    }
}

/// The fewest seeds whose reach was found to cover most of a mesh (with that mesh and number of
/// sub-steps): a support with at least as many goes to the whole-mesh sweep without another
/// search, for up to [`MESH_WIDE_REUSE`] calls, after which it is searched again. A search that
/// finds a narrower reach forgets it (seeds crowded into a corner).
#[derive(Debug, Clone, Copy, PartialEq)]
struct MeshWideReach {
    of: (u64, u32),
    fewest: usize,
    skips_left: u32,
}

/// Calls that may take the whole-mesh sweep on a seed count alone before the reach is searched
/// again: a wrong guess costs at most this many calls of sweeping cells out of reach.
const MESH_WIDE_REUSE: u32 = 32;

/// Reusable scratch memory of [`smooth_field`]; create once, pass to every call. It grows when the
/// mesh size changes and is reused otherwise.
#[derive(Debug, Clone, Default)]
pub struct DiffusionScratch {
    /// Zero between calls (grown with zeros), unless `rate_dirty`.
    rate: Vec<f64>,
    rate_dirty: bool,
    /// (owner, neighbour, conductance) of each internal face, packed for the sub-step loop.
    faces: Vec<(u32, u32, f64)>,
    /// dtau / V_c.
    step_over_volume: Vec<f64>,
    /// Gamma_c a_c (`paper`).
    weighted: Vec<f64>,
    diagonal: Vec<f64>,
    processor_conductance: Vec<f64>,
    processor_local: Vec<f64>,
    processor_remote: Vec<f64>,
    processor_gamma: Vec<f64>,
    /// Face layers from the non-zero cells (u32::MAX: beyond the reach of the last search).
    depth: Vec<u32>,
    /// Cells within reach, in the order found (breadth first, so by depth).
    active_cells: Vec<u32>,
    /// reach_end[d]: the number of `active_cells` within d face layers of the seeds.
    reach_end: Vec<usize>,
    /// The non-zero cells of the support, in cell order: of this call, and of the search that
    /// found `active_cells`.
    seeds: Vec<u32>,
    reach_seeds: Vec<u32>,
    /// Mesh and sub-steps that `active_cells` and `reach_end` were found for (`None`: stale).
    reach_of: Option<(u64, u32)>,
    /// What the searches that found most of the mesh within reach have taught (see
    /// [`MeshWideReach`]).
    mesh_wide_reach: Option<MeshWideReach>,
    /// Counts the searches that changed `active_cells`, and the changes of the operator (the
    /// conductances, or with `paper` Gamma, which scales the field and not the faces).
    reach_version: u64,
    conductance_version: u64,
    /// Counts the changes of `faces`' conductances alone, which a Gamma change under `paper`
    /// does not make: what the layouts made from `faces` (the grid's, the rows) are keyed on.
    face_version: u64,
    /// The faces the last incremental update rewrote (a face may come twice), when it made
    /// `face_version` from `face_version - 1` (`changed_faces_of`), so that a layout of the
    /// previous version needs only those faces laid again.
    changed_faces: Vec<u32>,
    changed_faces_of: Option<u64>,
    /// The face rows of `active_cells`, in their order: per entry the cell across and the
    /// conductance, packed so that the local sub-steps read them in sequence rather than through
    /// the mesh-wide face list; made for `rows_of` = (reach_version, face_version).
    row_start: Vec<usize>,
    row_entries: Vec<(u32, f64)>,
    rows_of: Option<(u64, u64)>,
    /// What the conductances, the diagonal and the local stability limit above were made from,
    /// so that a plan on the same mesh with the same Gamma (the common case from one coupling
    /// step to the next) reuses them.
    conductances_of: Option<ConductanceKey>,
    /// Version of the Gamma of `conductances_of`, when the caller gave one (a Gamma with the
    /// same version is the same, cell for cell).
    conductance_gamma_id: Option<u64>,
    /// Gamma of the cells and across the processor faces of `conductances_of`.
    conductance_gamma: Vec<f64>,
    conductance_processor_gamma: Vec<f64>,
    /// Pseudo-time step that `step_over_volume` was made for, m^2 (0: none).
    step_over_volume_of: f64,
    /// The one value of `step_over_volume`, when every cell has it (a uniform mesh).
    uniform_step_over_volume: Option<f64>,
    /// Stability limit of each cell, 0.9 V_c / D_c, m^2.
    cell_limit: Vec<f64>,
    /// Cells whose Gamma changed since `conductance_gamma`, then also their neighbours.
    changed_cells: Vec<u32>,
    /// Marks of the cells in `changed_cells` (all false between calls).
    touched: Vec<bool>,
    /// Unit responses of the current operator, for plans with few seeds (`DiffusionPlan`).
    responses: UnitResponses,
    /// Every plan sweeps (no unit responses): for comparisons and benchmarks.
    sweep_only: bool,
    /// Conductances by axis and the gathered field of the whole-mesh sweep on a grid.
    grid: GridScratch,
}

/// Identity of the conductances held by a [`DiffusionScratch`].
#[derive(Debug, Clone, Copy, PartialEq)]
struct ConductanceKey {
    mesh: u64,
    paper: bool,
    /// Local stability limit min_c 0.9 V_c / D_c, m^2 (before the reduction over the ranks).
    local_dtau_max: f64,
}

impl DiffusionScratch {
    /// Empty scratch.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// With `true`, every diffusion is swept sub-step by sub-step, never composed from unit
    /// responses (the results differ by round-off; for comparisons and benchmarks).
    pub fn set_sweep_only(&mut self, sweep_only: bool) {
        self.sweep_only = sweep_only;
    }

    /// The non-zero cells of the support of the last plan, in cell order.
    pub(crate) fn seeds(&self) -> &[u32] {
        &self.seeds
    }

    /// Number of unit responses held (tests).
    #[cfg(test)]
    pub(crate) fn responses_held(&self) -> usize {
        self.responses.held()
    }

    /// How many calls took the grid's uniform sweep (tests).
    #[cfg(test)]
    pub(crate) fn uniform_sweeps(&self) -> u64 {
        self.grid.uniform_sweeps()
    }

    /// How many calls took the grid's plane-wise sweep (tests).
    #[cfg(test)]
    pub(crate) fn plane_sweeps(&self) -> u64 {
        self.grid.plane_sweeps()
    }

    /// A bound on |entry| of the last composed field (`UnitResponses::last_bound`).
    pub(crate) fn composed_bound(&self) -> f64 {
        self.responses.last_bound()
    }

    /// The cells the responses of the last composed plan's seeds cover (a cell covered by two
    /// seeds comes twice).
    pub(crate) fn covered(&self) -> impl Iterator<Item = usize> + '_ {
        self.responses.covered(&self.seeds)
    }

    fn size_for(&mut self, n_cells: usize, n_faces: usize, n_processor: usize) {
        // `rate`, `weighted` and `processor_remote` are sized by `run_diffusion`, for its
        // number of components.
        if self.diagonal.len() != n_cells {
            self.diagonal.resize(n_cells, 0.0);
            self.step_over_volume.resize(n_cells, 0.0);
            self.cell_limit.resize(n_cells, f64::INFINITY);
        }
        if self.faces.len() != n_faces {
            self.faces.resize(n_faces, (0, 0, 0.0));
        }
        if self.processor_conductance.len() != n_processor {
            self.processor_conductance.resize(n_processor, 0.0);
            self.processor_gamma.resize(n_processor, 0.0);
        }
        grow(&mut self.processor_local, n_processor);
    }
}

/// Diffuses the per-volume cell field `field` over pseudo-time `tau` (m^2) in place:
///
/// V_c d a_c / d tau = sum_f F_f,  F_f = c_f (Gamma_N a_N - Gamma_P a_P) (`Paper`) or
/// c_f Gamma_f (a_N - a_P) (`Conservative`, `PerClass`), Gamma_f = 2 Gamma_P Gamma_N /
/// (Gamma_P + Gamma_N),
///
/// over the internal faces only (zero flux on boundary faces), so sum_c V_c a_c is conserved to
/// round-off. The continuous solution for Gamma = 1 is the convolution with the heat kernel
/// (4 pi tau)^(-3/2) exp(-r^2 / (4 tau)) (eq 14), of standard deviation sqrt(2 tau) per direction.
///
/// **Time integration.** Explicit Euler with n = max(`min_steps`, ceil(tau / dtau_max)) equal
/// sub-steps, dtau_max = 0.9 min_c V_c / D_c, D_c = Gamma_c sum_f c_f (`Paper`) or
/// sum_f c_f Gamma_f (`Conservative`). Under that limit every coefficient of the update is
/// non-negative: the field stays non-negative and the scheme is stable in the volume-weighted
/// 1-norm. Explicit was chosen over implicit because it needs no linear solver or matrix storage,
/// is exactly conservative, keeps positivity, and for the intended bandwidths (b of a few cells)
/// needs only tens of sweeps; on a uniform grid the discrete variance grows exactly as 2 tau.
///
/// `gamma` has one positive entry per cell. Returns the number of sub-steps taken (0 if
/// `tau == 0` or the mesh has no faces).
///
/// # Errors
/// [`CouplingError::LengthMismatch`], [`CouplingError::NonFinite`], [`CouplingError::InvalidValue`]
/// (gamma `<= 0`), [`CouplingError::OutOfRange`] (`tau` < 0, `min_steps` = 0), the topology's own
/// errors, or [`CouplingError::TooManySubsteps`] above [`MAX_SUBSTEPS`]. `field` is untouched on
/// error.
pub fn smooth_field(
    topology: &MeshTopology,
    gamma: &[f64],
    form: DiffusionForm,
    tau: f64,
    min_steps: usize,
    field: &mut [f64],
    scratch: &mut DiffusionScratch,
) -> Result<usize> {
    topology.validate()?;
    let n_cells = topology.n_cells();
    check_len("gamma", n_cells, gamma.len())?;
    check_len("field", n_cells, field.len())?;
    check_positive("gamma", gamma)?;
    check_finite("field", field)?;
    if !(tau.is_finite() && tau >= 0.0) {
        return Err(CouplingError::OutOfRange {
            key: "tau",
            value: tau,
            valid: "[0, inf) m2",
        });
    }
    if min_steps == 0 {
        return Err(CouplingError::OutOfRange {
            key: "diffusionSteps",
            value: 0.0,
            valid: "[1, inf)",
        });
    }
    diffuse(
        topology,
        &ProcessorFaces::default(),
        None,
        &mut SerialHalo,
        gamma,
        None,
        form,
        tau,
        min_steps,
        field,
        scratch,
    )
}

/// [`smooth_field`] without the input checks (the caller has validated everything), on a rank
/// of a decomposed mesh: the processor faces carry flux like internal faces, with the values on
/// the other side from `halo` (one exchange for Gamma, one per sub-step for the field), and the
/// stability limit is reduced over all ranks, so every rank takes the same sub-steps and the
/// result equals the serial one to round-off. Collective: every rank calls it with the same
/// `tau` and `min_steps`.
///
/// With `adjacency`, when fewer than half of the cells lie within `steps` face layers of the
/// non-zero cells (and of the processor faces), sub-step k + 1 visits only the cells within
/// k + 1 layers, each summing its own faces in face order: every other cell has exactly zero
/// rate, so the result is the same bit for bit, at a cost that follows the particles instead of
/// the mesh.
#[allow(clippy::too_many_arguments)]
pub(crate) fn diffuse(
    topology: &MeshTopology,
    processor: &ProcessorFaces,
    adjacency: Option<&CellFaces>,
    halo: &mut dyn Halo,
    gamma: &[f64],
    gamma_id: Option<u64>,
    form: DiffusionForm,
    tau: f64,
    min_steps: usize,
    field: &mut [f64],
    scratch: &mut DiffusionScratch,
) -> Result<usize> {
    let plan = plan_diffusion(
        topology, processor, adjacency, halo, gamma, gamma_id, form, tau, min_steps, field, scratch,
    )?;
    let field = field.as_chunks_mut::<1>().0;
    Ok(run_diffusion(
        processor, adjacency, halo, gamma, plan, field, scratch,
    ))
}

/// Sub-step count and cell/face reach of one diffusion, set up in `scratch` by
/// [`plan_diffusion`] and used by [`run_diffusion`]: fields with the same Gamma, tau and support
/// (or a smaller one) share one plan, so the face conductances, the stability limit (a global
/// reduction), the Gamma halo exchange and the reach search are done once for all of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct DiffusionPlan {
    steps: usize,
    local: bool,
    paper: bool,
    /// Composed from the unit responses of the seeds (`responses.rs`) instead of swept.
    composed: bool,
}

impl DiffusionPlan {
    /// The plan composes the field from unit responses (serial, few seeds): the field must be
    /// zero outside [`DiffusionScratch::seeds`], and [`DiffusionScratch::covered`] lists the
    /// cells the result can be non-zero in.
    pub(crate) fn composed(&self) -> bool {
        self.composed
    }
}

/// The set-up half of [`diffuse`]: face conductances, sub-steps and, with `adjacency`, the reach
/// of the non-zero cells of `support`. Collective (one reduction, one halo exchange).
#[allow(clippy::too_many_arguments)]
pub(crate) fn plan_diffusion(
    topology: &MeshTopology,
    processor: &ProcessorFaces,
    adjacency: Option<&CellFaces>,
    halo: &mut dyn Halo,
    gamma: &[f64],
    gamma_id: Option<u64>,
    form: DiffusionForm,
    tau: f64,
    min_steps: usize,
    support: &[f64],
    scratch: &mut DiffusionScratch,
) -> Result<DiffusionPlan> {
    let n_cells = topology.n_cells();
    let n_faces = topology.n_faces();
    let n_processor = processor.len();
    let idle = DiffusionPlan {
        steps: 0,
        local: false,
        paper: false,
        composed: false,
    };
    if tau == 0.0 {
        return Ok(idle);
    }
    scratch.size_for(n_cells, n_faces, n_processor);
    let paper = form == DiffusionForm::Paper;

    // Gamma on the other side of the processor faces.
    for (l, &c) in scratch.processor_local.iter_mut().zip(processor.cells) {
        *l = gamma[c as usize];
    }
    halo.exchange(
        &scratch.processor_local[..n_processor],
        &mut scratch.processor_gamma,
    );

    // Only a mesh owned by a `DiffusionMesh` has an identity (its slices cannot change).
    let mesh = adjacency.map(CellFaces::id);
    let same_mesh = scratch.conductances_of.filter(|key| {
        Some(key.mesh) == mesh
            && key.paper == paper
            && scratch.conductance_processor_gamma == scratch.processor_gamma
    });
    // A kept mesh identity means an owned mesh, hence `adjacency`. Gamma unchanged: the kept
    // conductances; changed in a few cells (the regions' edges moved with the particles): only
    // the faces and diagonals around them are redone.
    let kept = match (same_mesh, adjacency) {
        // The Gamma of the held conductances, by its version: nothing to compare.
        (Some(key), Some(_)) if gamma_id.is_some() && gamma_id == scratch.conductance_gamma_id => {
            Some(key.local_dtau_max)
        }
        (Some(key), Some(adjacency)) => update_conductances(
            topology,
            processor,
            adjacency,
            gamma,
            paper,
            key.local_dtau_max,
            scratch,
        ),
        _ => None,
    };
    scratch.conductance_gamma_id = gamma_id.filter(|_| mesh.is_some());
    let local_dtau_max = match kept {
        Some(local_dtau_max) => {
            if let Some(key) = scratch.conductances_of.as_mut() {
                key.local_dtau_max = local_dtau_max;
            }
            local_dtau_max
        }
        None => {
            // `paper`'s face conductances are the mesh's coefficients: on the mesh they were
            // laid for with `paper`, the full pass rewrites the same values.
            let faces_kept = paper
                && scratch
                    .conductances_of
                    .is_some_and(|key| Some(key.mesh) == mesh && key.paper);
            let local_dtau_max = conductances(topology, processor, gamma, paper, scratch);
            if !faces_kept {
                scratch.face_version += 1;
                scratch.changed_faces_of = None;
            }
            scratch.conductances_of = mesh.map(|mesh| ConductanceKey {
                mesh,
                paper,
                local_dtau_max,
            });
            if mesh.is_some() {
                scratch.conductance_gamma.clear();
                scratch.conductance_gamma.extend_from_slice(gamma);
                scratch
                    .conductance_processor_gamma
                    .clone_from(&scratch.processor_gamma);
            }
            scratch.step_over_volume_of = 0.0;
            local_dtau_max
        }
    };
    let dtau_max = halo.reduce_min(local_dtau_max);
    if !dtau_max.is_finite() {
        return Ok(idle); // no face with a non-zero coefficient on any rank
    }
    let needed = (tau / dtau_max).ceil();
    if needed > MAX_SUBSTEPS as f64 {
        return Err(CouplingError::TooManySubsteps {
            needed: needed.min(usize::MAX as f64) as usize,
            limit: MAX_SUBSTEPS,
        });
    }
    let steps = min_steps.max(needed as usize);
    if steps > MAX_SUBSTEPS {
        return Err(CouplingError::TooManySubsteps {
            needed: steps,
            limit: MAX_SUBSTEPS,
        });
    }
    let dtau = tau / steps as f64;
    if scratch.step_over_volume_of.to_bits() != dtau.to_bits() {
        for (s, &v) in scratch
            .step_over_volume
            .iter_mut()
            .zip(topology.cell_volumes)
        {
            *s = dtau / v;
        }
        let first = scratch.step_over_volume.first().copied();
        scratch.uniform_step_over_volume =
            first.filter(|&s0| scratch.step_over_volume.iter().all(|&s| s == s0));
        scratch.step_over_volume_of = dtau;
    }

    // Few seeds, apart: composed from their unit responses. Serial meshes only (a rank without
    // processor faces has no halo partner: its sub-steps exchange nothing), so the rank's
    // sweeps need nothing from another rank; a single seed cannot overlap another, and needs
    // no search of its reach.
    let composable = !scratch.sweep_only && processor.is_empty();
    let reach = adjacency.map_or(Reach::Mesh, |adj| {
        reach_of_support(
            adj, topology, processor, support, steps, composable, scratch,
        )
    });
    let n_seeds = scratch.seeds.len();
    // `local`: the cells within reach are listed for the narrow-band sweep.
    let local = reach == Reach::Local;
    let composed = reach == Reach::Single
        || (reach == Reach::Local
            && composable
            && n_seeds <= responses::MAX_SEEDS
            && n_seeds as f64 * responses::octahedron_cells(steps)
                <= responses::OVERLAP_LIMIT * scratch.active_cells.len() as f64);
    Ok(DiffusionPlan {
        steps,
        local,
        paper,
        composed,
    })
}

/// Face and processor-face conductances and the per-cell diagonal of the explicit update into
/// `scratch`; returns this rank's stability limit min_c 0.9 V_c / D_c (m^2, +inf without faces).
fn conductances(
    topology: &MeshTopology,
    processor: &ProcessorFaces,
    gamma: &[f64],
    paper: bool,
    scratch: &mut DiffusionScratch,
) -> f64 {
    let harmonic = |a: f64, b: f64| 2.0 * a * b / (a + b);
    let (n_faces, n_processor) = (topology.n_faces(), processor.len());
    scratch.diagonal.fill(0.0);

    for f in 0..n_faces {
        let (p, n) = topology.cells_of(f);
        let c = topology.face_coefficient[f];
        // Cell indices fit u32: they come from i32 values checked to be >= 0.
        if paper {
            scratch.faces[f] = (p as u32, n as u32, c);
            scratch.diagonal[p] += c * gamma[p];
            scratch.diagonal[n] += c * gamma[n];
        } else {
            let g = harmonic(gamma[p], gamma[n]);
            scratch.faces[f] = (p as u32, n as u32, c * g);
            scratch.diagonal[p] += c * g;
            scratch.diagonal[n] += c * g;
        }
    }
    for i in 0..n_processor {
        let p = processor.cells[i] as usize;
        let c = processor.coefficient[i];
        if paper {
            scratch.processor_conductance[i] = c;
            scratch.diagonal[p] += c * gamma[p];
        } else {
            let g = harmonic(gamma[p], scratch.processor_gamma[i]);
            scratch.processor_conductance[i] = c * g;
            scratch.diagonal[p] += c * g;
        }
    }
    for ((limit, &d), &v) in scratch
        .cell_limit
        .iter_mut()
        .zip(&scratch.diagonal)
        .zip(topology.cell_volumes)
    {
        *limit = cell_limit(d, v);
    }
    scratch.conductance_version += 1;
    smallest(&scratch.cell_limit)
}

/// The stability limit of one cell, 0.9 V_c / D_c (m^2; +inf for a cell without flux).
#[inline]
fn cell_limit(diagonal: f64, volume: f64) -> f64 {
    if diagonal > 0.0 {
        STABILITY_SAFETY * volume / diagonal
    } else {
        f64::INFINITY
    }
}

/// The smallest entry (+inf for none); `values` hold no NaN (stability limits: positive or +inf).
fn smallest(values: &[f64]) -> f64 {
    fold_in_lanes(values, f64::INFINITY, smaller)
}

/// [`conductances`] for a Gamma that differs from the one `scratch` holds in a few cells (the
/// processor-face Gamma unchanged): the faces of the changed cells get new conductances, and the
/// diagonal of every cell that one of them touches is summed anew over that cell's faces in
/// face order, internal faces first, as the full pass does, so every value is the same to the
/// bit. Returns the new stability limit (`kept_limit`, the one of the held conductances, when
/// no cell changed), or `None` (nothing written) when so many cells changed that the full pass
/// is cheaper.
fn update_conductances(
    topology: &MeshTopology,
    processor: &ProcessorFaces,
    adjacency: &CellFaces,
    gamma: &[f64],
    paper: bool,
    kept_limit: f64,
    scratch: &mut DiffusionScratch,
) -> Option<f64> {
    let n_cells = topology.n_cells();
    let DiffusionScratch {
        faces,
        diagonal,
        processor_conductance,
        processor_gamma,
        conductance_gamma,
        changed_cells,
        touched,
        cell_limit: limits,
        conductance_version,
        face_version,
        changed_faces,
        changed_faces_of,
        ..
    } = scratch;
    changed_cells.clear();
    for (c, (&new, &old)) in gamma.iter().zip(conductance_gamma.iter()).enumerate() {
        if new.to_bits() != old.to_bits() {
            if changed_cells.len() >= n_cells / INCREMENTAL_FRACTION {
                changed_cells.clear();
                return None;
            }
            changed_cells.push(c as u32);
        }
    }
    if changed_cells.is_empty() {
        return Some(kept_limit);
    }
    let harmonic = |a: f64, b: f64| 2.0 * a * b / (a + b);
    if touched.len() != n_cells {
        touched.clear();
        touched.resize(n_cells, false);
    }
    // The cells whose diagonal changes (listed in `changed_cells` from here on): the changed
    // ones and, with `conservative` (whose face conductances depend on both sides' Gamma),
    // their neighbours.
    let n_changed = changed_cells.len();
    for &c in changed_cells.iter() {
        touched[c as usize] = true;
        conductance_gamma[c as usize] = gamma[c as usize];
    }
    if !paper {
        changed_faces.clear();
        for k in 0..n_changed {
            let c = changed_cells[k] as usize;
            for &f in adjacency.of(c) {
                changed_faces.push(f);
                let f = f as usize;
                let (p, n) = topology.cells_of(f);
                faces[f].2 = topology.face_coefficient[f] * harmonic(gamma[p], gamma[n]);
            }
            for &other in adjacency.neighbours_of(c) {
                if !touched[other as usize] {
                    touched[other as usize] = true;
                    changed_cells.push(other);
                }
            }
        }
        *face_version += 1;
        *changed_faces_of = Some(*face_version);
    }
    for &c in changed_cells.iter() {
        let c = c as usize;
        let mut d = 0.0;
        for &f in adjacency.of(c) {
            let f = f as usize;
            d += if paper {
                topology.face_coefficient[f] * gamma[c]
            } else {
                faces[f].2
            };
        }
        diagonal[c] = d;
    }
    for i in 0..processor.len() {
        let p = processor.cells[i] as usize;
        if !touched[p] {
            continue;
        }
        let c = processor.coefficient[i];
        if paper {
            diagonal[p] += c * gamma[p];
        } else {
            let g = harmonic(gamma[p], processor_gamma[i]);
            processor_conductance[i] = c * g;
            diagonal[p] += c * g;
        }
    }
    for &c in changed_cells.iter() {
        let c = c as usize;
        limits[c] = cell_limit(diagonal[c], topology.cell_volumes[c]);
        touched[c] = false;
    }
    *conductance_version += 1;
    Some(smallest(limits))
}

/// The sub-steps of a [`DiffusionPlan`] on `field`, whose non-zero cells must lie within the
/// plan's support. Collective (one halo exchange per sub-step and component). Returns the
/// sub-steps taken.
///
/// `N` components per cell are diffused together, each exactly as it would be alone (same
/// operations in the same order, so the same bits): one pass over the faces per sub-step for
/// all of them, which is what makes the four exchange fields of `smoothExchange` cheap.
pub(crate) fn run_diffusion<const N: usize>(
    processor: &ProcessorFaces,
    adjacency: Option<&CellFaces>,
    halo: &mut dyn Halo,
    gamma: &[f64],
    plan: DiffusionPlan,
    field: &mut [[f64; N]],
    scratch: &mut DiffusionScratch,
) -> usize {
    let DiffusionPlan {
        steps,
        local,
        paper,
        composed,
    } = plan;
    if steps == 0 {
        // An idle plan (tau = 0, or no face with flux on any rank): nothing to set up or sweep,
        // on every rank alike.
        return 0;
    }
    if let (true, Some(adjacency)) = (composed, adjacency) {
        let key = (
            adjacency.id(),
            scratch.conductance_version,
            steps,
            scratch.step_over_volume_of.to_bits(),
            paper,
        );
        let operator = Operator {
            adjacency,
            faces: &scratch.faces,
            step_over_volume: &scratch.step_over_volume,
            paper_gamma: paper.then_some(gamma),
            steps,
        };
        scratch
            .responses
            .diffuse(key, operator, &scratch.seeds, field);
        return steps;
    }
    // The whole mesh (serial, or a rank of a decomposed box: `simple` keeps the ranks' cells in
    // (i, j, k) order) on a grid: the internal faces' rates gathered by axis, the same bits.
    let grid = adjacency.filter(|_| !local).and_then(|adjacency| {
        let grid = adjacency.grid()?;
        let key = (adjacency.id(), scratch.face_version);
        let update = (scratch.changed_faces_of == Some(scratch.face_version))
            .then(|| (scratch.face_version - 1, &scratch.changed_faces[..]));
        scratch
            .grid
            .set_conductances(grid, field.len(), &scratch.faces, key, update);
        Some(grid)
    });
    // Serial: each sub-step updates the field from the rates it gathers, with no processor faces
    // to add (`conservative` keeps the field in the grid's two buffers until the last).
    if let (Some(grid), true) = (grid, processor.is_empty()) {
        let gamma = paper.then_some(gamma);
        scratch.grid.substeps(
            grid,
            gamma,
            &scratch.step_over_volume,
            scratch.uniform_step_over_volume,
            field,
            steps,
        );
        return steps;
    }
    let (n_cells, n_processor) = (field.len(), processor.len());
    grow(&mut scratch.rate, N * n_cells);
    grow(&mut scratch.weighted, N * n_cells);
    grow(&mut scratch.processor_local, N * n_processor);
    grow(&mut scratch.processor_remote, N * n_processor);
    let DiffusionScratch {
        rate,
        faces,
        step_over_volume,
        uniform_step_over_volume,
        weighted,
        processor_conductance,
        processor_local,
        processor_remote,
        processor_gamma,
        active_cells,
        reach_end,
        reach_version,
        face_version,
        row_start,
        row_entries,
        rows_of,
        rate_dirty,
        grid: grid_scratch,
        ..
    } = scratch;
    let adjacency = adjacency.filter(|_| local);
    if let Some(adjacency) = adjacency {
        let version = (*reach_version, *face_version);
        if *rows_of != Some(version) {
            pack_rows(adjacency, faces, active_cells, row_start, row_entries);
            *rows_of = Some(version);
        }
    }
    let rate = rate[..N * n_cells].as_chunks_mut::<N>().0;
    let weighted = weighted[..N * n_cells].as_chunks_mut::<N>().0;
    // Component-major: N blocks of the processor faces, exchanged in one call.
    let processor_local = &mut processor_local[..N * n_processor];
    let processor_remote = &mut processor_remote[..N * n_processor];
    // Every sub-step leaves the rates it wrote at zero, so they are all zero between calls;
    // only a call that stopped half-way (a panic) leaves work to do here.
    if *rate_dirty {
        rate.fill([0.0; N]);
    }
    *rate_dirty = true;
    // The exchange of the processor cells' values and their faces' fluxes into the rates: one
    // collective call per sub-step, on every rank, with or without processor faces; one
    // message per neighbour rank for all N components.
    let mut processor_faces = |field: &[[f64; N]], rate: &mut [[f64; N]]| {
        for (j, part) in processor_local
            .chunks_exact_mut(n_processor.max(1))
            .enumerate()
        {
            for (l, &c) in part.iter_mut().zip(processor.cells) {
                *l = field[c as usize][j];
            }
        }
        halo.exchange(processor_local, processor_remote);
        for i in 0..n_processor {
            let p = processor.cells[i] as usize;
            let k = processor_conductance[i];
            for j in 0..N {
                let remote = processor_remote[j * n_processor + i];
                rate[p][j] += if paper {
                    k * (processor_gamma[i] * remote - gamma[p] * field[p][j])
                } else {
                    k * (remote - field[p][j])
                };
            }
        }
    };
    // A rank of a decomposed box with `conservative`: the field stays in the grid's buffers.
    if let (Some(grid), false) = (grid, paper) {
        grid_scratch.substeps_with_processor_faces(
            grid,
            step_over_volume,
            *uniform_step_over_volume,
            processor.cells,
            field,
            rate,
            steps,
            processor_faces,
        );
        *rate_dirty = false;
        return steps;
    }
    if adjacency.is_some() && paper {
        weighted.fill([0.0; N]); // zero outside the reach, as the field there
    }
    for step in 0..steps {
        // Local: at the start of sub-step `step` the field is zero beyond `step` layers of the
        // seeds, so only the cells within `step + 1` layers (a prefix of the breadth-first
        // list) can get a non-zero rate, and Gamma a is non-zero only within `step` layers.
        let live = |layers: usize| &active_cells[..reach_end[layers.min(steps)]];
        // The face flux is k (s_N - s_P) with s = Gamma a (`paper`) or s = a; a grid gathers
        // from its own padded copy of s.
        if paper && grid.is_none() {
            let scale = |w: &mut [f64; N], g: f64, a: &[f64; N]| {
                for j in 0..N {
                    w[j] = g * a[j];
                }
            };
            if adjacency.is_some() {
                for &c in live(step) {
                    let c = c as usize;
                    scale(&mut weighted[c], gamma[c], &field[c]);
                }
            } else {
                for ((w, &g), a) in weighted.iter_mut().zip(gamma).zip(field.iter()) {
                    scale(w, g, a);
                }
            }
        }
        let source: &[[f64; N]] = if paper { weighted } else { field };
        if let Some(grid) = grid {
            grid_scratch.internal_rates(grid, paper.then_some(gamma), field, rate);
        } else if adjacency.is_some() {
            gather_face_fluxes(live(step + 1), row_start, row_entries, source, rate);
        } else {
            add_face_fluxes(faces.iter().copied(), source, rate);
        }
        processor_faces(field, rate);
        let update = |a: &mut [f64; N], r: &mut [f64; N], s: f64| {
            for j in 0..N {
                a[j] += r[j] * s;
                r[j] = 0.0;
            }
        };
        if adjacency.is_some() {
            for &c in live(step + 1) {
                let c = c as usize;
                update(&mut field[c], &mut rate[c], step_over_volume[c]);
            }
        } else {
            for ((a, r), &s) in field
                .iter_mut()
                .zip(rate.iter_mut())
                .zip(step_over_volume.iter())
            {
                update(a, r, s);
            }
        }
    }
    *rate_dirty = false;
    steps
}

/// Grows `v` to at least `len` entries (never shrinks: a buffer sized for four components keeps
/// serving the one-component calls without reallocating).
pub(crate) fn grow(v: &mut Vec<f64>, len: usize) {
    if v.len() < len {
        v.resize(len, 0.0);
    }
}

/// rate_P += F, rate_N -= F with F = k (s_N - s_P) for every face (owner P, neighbour N, k),
/// per component.
/// (Summing the owner's share in a register while the owner repeats was 5 % faster on a box
/// mesh but 20 % slower on the O-grid pipe, whose irregular runs defeat the branch predictor.)
#[inline]
fn add_face_fluxes<const N: usize>(
    faces: impl Iterator<Item = (u32, u32, f64)>,
    source: &[[f64; N]],
    rate: &mut [[f64; N]],
) {
    for (p, n, k) in faces {
        let (p, n) = (p as usize, n as usize);
        let (sp, sn) = (source[p], source[n]);
        for j in 0..N {
            let flux = k * (sn[j] - sp[j]);
            rate[p][j] += flux;
            rate[n][j] -= flux;
        }
    }
}

/// The rates of `cells` alone, each summed over its own faces in face order: rate_c +=
/// k (s_other - s_c) per face. That is bitwise the sweep's [`add_face_fluxes`], which adds
/// k (s_N - s_P) at the owner and subtracts it at the neighbour: x - y is exactly -(y - x) and
/// k (-x) exactly -(k x), and a sum that starts at +0 never becomes -0, so the only difference,
/// the sign of a zero flux, cannot show. Each cell's faces come in face order, as in the sweep,
/// so each rate has the sweep's bits, while the cells left out cost nothing.
#[inline]
fn gather_face_fluxes<const N: usize>(
    cells: &[u32],
    row_start: &[usize],
    row_entries: &[(u32, f64)],
    source: &[[f64; N]],
    rate: &mut [[f64; N]],
) {
    for (i, &c) in cells.iter().enumerate() {
        let c = c as usize;
        let own = source[c];
        let mut r = [0.0; N];
        for &(other, k) in &row_entries[row_start[i]..row_start[i + 1]] {
            let across = source[other as usize];
            for j in 0..N {
                r[j] += k * (across[j] - own[j]);
            }
        }
        rate[c] = r;
    }
}

/// The face rows of `cells` ([`DiffusionScratch::row_entries`]): per face of each, in face
/// order, the cell across and the face's conductance.
fn pack_rows(
    adjacency: &CellFaces,
    faces: &[(u32, u32, f64)],
    cells: &[u32],
    row_start: &mut Vec<usize>,
    row_entries: &mut Vec<(u32, f64)>,
) {
    row_start.clear();
    row_entries.clear();
    row_start.push(0);
    for &c in cells {
        let c = c as usize;
        for (&f, &other) in adjacency.of(c).iter().zip(adjacency.neighbours_of(c)) {
            row_entries.push((other, faces[f as usize].2));
        }
        row_start.push(row_entries.len());
    }
}

/// What [`reach_of_support`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Reach {
    /// Too many cells within reach: sweep the whole mesh.
    Mesh,
    /// The cells within reach are listed (`active_cells`).
    Local,
    /// One non-zero cell, to be composed from its response (nothing listed).
    Single,
}

/// Lists the cells within `steps` face layers of the non-zero cells and of the processor-face
/// cells (breadth first over `adjacency`, so in order of depth) and how many are within each
/// number of layers: [`Reach::Local`], or [`Reach::Mesh`] (use the whole mesh) when more than
/// half of the cells are within reach. With `single_composes`, a field with one non-zero cell
/// gives [`Reach::Single`] without the search.
#[allow(clippy::too_many_arguments)]
fn reach_of_support(
    adjacency: &CellFaces,
    topology: &MeshTopology,
    processor: &ProcessorFaces,
    field: &[f64],
    steps: usize,
    single_composes: bool,
    scratch: &mut DiffusionScratch,
) -> Reach {
    let n_cells = topology.n_cells();
    let limit = n_cells / 2;
    let steps = u32::try_from(steps).unwrap_or(u32::MAX);
    let DiffusionScratch {
        depth,
        active_cells,
        reach_end,
        seeds,
        reach_seeds,
        reach_of,
        reach_version,
        mesh_wide_reach,
        ..
    } = scratch;
    // A dense field reaches most of the mesh anyway: skip the search (results are the same).
    let most_seeds = n_cells / (2 * steps as usize + 1);
    seeds.clear();
    // Blocks of zeros (most of a sparse field) are passed after one branch-free test.
    const BLOCK: usize = 32;
    for (b, block) in field.chunks(BLOCK).enumerate() {
        if !block.iter().fold(false, |any, &a| any | (a != 0.0)) {
            continue;
        }
        for (i, &a) in block.iter().enumerate() {
            if a != 0.0 {
                if seeds.len() + processor.len() >= most_seeds {
                    *reach_of = None;
                    return Reach::Mesh;
                }
                seeds.push((b * BLOCK + i) as u32);
            }
        }
    }
    // One seed to be composed from its response: its reach is not needed (`active_cells` stays
    // that of `reach_seeds`).
    if single_composes && seeds.len() == 1 {
        return Reach::Single;
    }
    // The same seeds as the last search on this mesh (a particle that stays in its cell): the
    // same reach.
    let key = (adjacency.id(), steps);
    if *reach_of == Some(key) && seeds == reach_seeds {
        return Reach::Local;
    }
    // As many seeds as a support that reached most of this mesh (a dense bed whose particles
    // move): most of the mesh again, most likely. Either sweep gives the same bits (but for
    // the sign of a -0 outside the reach, which the whole-mesh sweep makes +0: the models'
    // fields either have none or discard those cells), so the guess can only cost time, and
    // the search it saves costs about one whole-mesh sub-step.
    if let Some(known) = mesh_wide_reach.as_mut() {
        if known.of == key && seeds.len() >= known.fewest && known.skips_left > 0 {
            known.skips_left -= 1;
            return Reach::Mesh;
        }
    }
    *reach_of = None;
    *reach_version += 1;
    reach_seeds.clone_from(seeds);
    // `depth` is u32::MAX everywhere but at the cells listed by the previous search.
    if depth.len() != n_cells {
        depth.clear();
        depth.resize(n_cells, u32::MAX);
    } else {
        for &c in active_cells.iter() {
            depth[c as usize] = u32::MAX;
        }
    }
    active_cells.clear();
    let seeds = seeds
        .iter()
        .map(|&c| c as usize)
        .chain(processor.cells.iter().map(|&c| c as usize));
    let mut too_many = false;
    for c in seeds {
        if depth[c] != 0 {
            depth[c] = 0;
            active_cells.push(c as u32);
            if active_cells.len() > limit {
                too_many = true;
                break;
            }
        }
    }
    // Breadth first: the list is in order of depth.
    let mut head = 0;
    while head < active_cells.len() && !too_many {
        let c = active_cells[head] as usize;
        head += 1;
        let d = depth[c];
        if d >= steps {
            continue;
        }
        for &other in adjacency.neighbours_of(c) {
            let other = other as usize;
            if depth[other] == u32::MAX {
                depth[other] = d + 1;
                active_cells.push(other as u32);
                if active_cells.len() > limit {
                    too_many = true;
                    break;
                }
            }
        }
    }
    if too_many {
        let found = reach_seeds.len();
        let fewest = match *mesh_wide_reach {
            Some(known) if known.of == key => known.fewest.min(found),
            _ => found,
        };
        *mesh_wide_reach = Some(MeshWideReach {
            of: key,
            fewest,
            skips_left: MESH_WIDE_REUSE,
        });
        return Reach::Mesh;
    }
    if mesh_wide_reach.is_some_and(|known| known.of == key) {
        *mesh_wide_reach = None;
    }
    // reach_end[d]: how many listed cells are within d layers.
    reach_end.clear();
    reach_end.resize(steps as usize + 1, 0);
    for &c in active_cells.iter() {
        reach_end[depth[c as usize] as usize] += 1;
    }
    for d in 1..reach_end.len() {
        reach_end[d] += reach_end[d - 1];
    }
    *reach_of = Some(key);
    Reach::Local
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::BoxMesh;

    fn total(field: &[f64], volumes: &[f64]) -> f64 {
        field.iter().zip(volumes).map(|(a, v)| a * v).sum()
    }

    /// A support whose reach covered most of the mesh is remembered by its seed count: as
    /// many seeds again (the dense bed a step later) go to the whole-mesh sweep without a new
    /// search for a while, fewer are searched again, a narrow reach found later forgets the
    /// count, and a sparse support is listed as before.
    #[test]
    fn a_dense_support_skips_the_search_the_second_time() {
        let m = BoxMesh::new(20, 20, 20, 0.01);
        let topology = m.topology();
        let adjacency = super::super::halo::CellFaces::new(&topology);
        let processor = ProcessorFaces::default();
        let mut scratch = DiffusionScratch::default();
        let n = m.volumes.len();
        let support = |every: usize, offset: usize| -> Vec<f64> {
            (0..n)
                .map(|c| {
                    if (c + offset).is_multiple_of(every) {
                        1.0
                    } else {
                        0.0
                    }
                })
                .collect()
        };
        let reach = |field: &[f64], scratch: &mut DiffusionScratch| {
            let r = reach_of_support(&adjacency, &topology, &processor, field, 2, false, scratch);
            (r, scratch.reach_version)
        };
        // One cell in 7: below the seed-count shortcut (n / 5), but 2 layers reach everything.
        let (r, searches) = reach(&support(7, 0), &mut scratch);
        assert_eq!(r, Reach::Mesh);
        assert_eq!(searches, 1);
        // The seeds moved by a cell, as many (1143 of them): whole mesh, no search.
        assert_eq!(reach(&support(7, 6), &mut scratch), (Reach::Mesh, 1));
        // Fewer seeds (one in 9): searched again, still most of the mesh.
        assert_eq!(reach(&support(9, 0), &mut scratch), (Reach::Mesh, 2));
        // More seeds again: no search, for MESH_WIDE_REUSE calls; then one.
        for _ in 0..MESH_WIDE_REUSE {
            assert_eq!(reach(&support(8, 0), &mut scratch), (Reach::Mesh, 2));
        }
        assert_eq!(reach(&support(8, 0), &mut scratch), (Reach::Mesh, 3));
        // As many seeds, crowded into the bottom layers (z < 3): the guess stands until the
        // next search, which finds the narrow reach and forgets the count.
        let crowded: Vec<f64> = (0..n).map(|c| if c < 1200 { 1.0 } else { 0.0 }).collect();
        for _ in 0..MESH_WIDE_REUSE {
            assert_eq!(reach(&crowded, &mut scratch), (Reach::Mesh, 3));
        }
        assert_eq!(reach(&crowded, &mut scratch), (Reach::Local, 4));
        assert_eq!(reach(&support(7, 0), &mut scratch), (Reach::Mesh, 5));
        // A few seeds: a search, and a list of their neighbourhoods.
        let (r, searches) = reach(&support(997, 0), &mut scratch);
        assert_eq!((r, searches), (Reach::Local, 6));
        assert!(scratch.active_cells.len() < n / 2);
    }

    #[test]
    fn topology_rejects_bad_faces() {
        let v = [1.0; 2];
        assert!(MeshTopology::new(&[0], &[1], &[1.0], &v, &v).is_ok());
        assert!(matches!(
            MeshTopology::new(&[0], &[2], &[1.0], &v, &v),
            Err(CouplingError::InvalidFace { face: 0, .. })
        ));
        assert!(matches!(
            MeshTopology::new(&[1], &[1], &[1.0], &v, &v),
            Err(CouplingError::InvalidFace { .. })
        ));
        assert!(matches!(
            MeshTopology::new(&[0], &[1], &[-1.0], &v, &v),
            Err(CouplingError::InvalidValue { .. })
        ));
        assert!(matches!(
            MeshTopology::new(&[0], &[1], &[1.0], &v, &[1.0]),
            Err(CouplingError::LengthMismatch { .. })
        ));
    }

    #[test]
    fn form_names_round_trip() {
        for &name in DiffusionForm::VALID_NAMES {
            assert_eq!(DiffusionForm::from_name(name).unwrap().name(), name);
        }
        let e = DiffusionForm::from_name("implicit").unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown diffusionForm model 'implicit': valid diffusionForm models are: \
             conservative, paper, perClass"
        );
    }

    /// On a uniform 1D grid the discrete variance grows exactly by 2 tau (heat kernel, eq 14).
    #[test]
    fn variance_grows_as_two_tau() {
        let m = BoxMesh::new(61, 1, 1, 1.0);
        let topo = m.topology();
        let gamma = vec![1.0; 61];
        let mut scratch = DiffusionScratch::new();
        for form in [DiffusionForm::Paper, DiffusionForm::Conservative] {
            let mut a = vec![0.0; 61];
            a[30] = 1.0;
            let tau = 3.0;
            let steps = smooth_field(&topo, &gamma, form, tau, 1, &mut a, &mut scratch).unwrap();
            // dtau_max = 0.9 * 1 / 2 = 0.45 -> 7 sub-steps; the support grows 1 cell per step.
            assert_eq!(steps, 7);
            assert_eq!(a[30 - 8], 0.0);
            let mass: f64 = a.iter().sum();
            let var: f64 = a
                .iter()
                .enumerate()
                .map(|(i, x)| x * (i as f64 - 30.0).powi(2))
                .sum::<f64>()
                / mass;
            assert!((mass - 1.0).abs() < 1e-14);
            assert!((var - 2.0 * tau).abs() < 1e-12, "variance {var}");
            assert!(a.iter().all(|&x| x >= 0.0));
        }
    }

    #[test]
    fn uniform_field_stays_uniform() {
        let m = BoxMesh::new(6, 5, 4, 0.01);
        let topo = m.topology();
        let mut scratch = DiffusionScratch::new();
        let n = m.volumes.len();
        let uniform = vec![1.0; n];
        let jump: Vec<f64> = (0..n).map(|c| if c % 6 < 3 { 1.0 } else { 1e-3 }).collect();
        let tau = 4e-4;
        for (gamma, form, stays) in [
            (&uniform, DiffusionForm::Paper, true),
            (&uniform, DiffusionForm::Conservative, true),
            (&jump, DiffusionForm::Conservative, true),
            (&jump, DiffusionForm::Paper, false),
        ] {
            let mut a = vec![0.3; n];
            smooth_field(&topo, gamma, form, tau, 1, &mut a, &mut scratch).unwrap();
            let max_dev = a.iter().map(|x| (x - 0.3).abs()).fold(0.0, f64::max);
            assert_eq!(max_dev < 1e-14, stays, "{form:?}: deviation {max_dev}");
            assert!((total(&a, &m.volumes) - 0.3 * total(&uniform, &m.volumes)).abs() < 1e-18);
        }
    }

    /// Two equal cells across a Gamma jump (1 | 0.001): the printed form piles the field up in
    /// the low-Gamma cell (steady a_2 / a_1 = 1000), the conservative form evens it out (a_2 = a_1).
    #[test]
    fn paper_and_conservative_differ_at_gamma_jump() {
        let v = [1.0; 2];
        let topo = MeshTopology::new(&[0], &[1], &[1.0], &v, &v).unwrap();
        let gamma = [1.0, 1e-3];
        let mut scratch = DiffusionScratch::new();

        // Paper: relaxation rate (Gamma_1 + Gamma_2) c / V = 1.001; tau = 50 -> e^-50.
        let mut a = [1.0, 0.0];
        smooth_field(
            &topo,
            &gamma,
            DiffusionForm::Paper,
            50.0,
            1,
            &mut a,
            &mut scratch,
        )
        .unwrap();
        assert!(
            (a[1] / a[0] - 1000.0).abs() < 1e-9 * 1000.0,
            "ratio {}",
            a[1] / a[0]
        );
        assert!((a[0] + a[1] - 1.0).abs() < 1e-14);

        // Conservative: rate 2 Gamma_f c / V with Gamma_f = 2e-3 / 1.001; tau = 12500 -> e^-50.
        // 200 sub-steps: each damps the difference by 1 - 62.5 * 4e-3 = 0.75.
        let mut b = [1.0, 0.0];
        smooth_field(
            &topo,
            &gamma,
            DiffusionForm::Conservative,
            12_500.0,
            200,
            &mut b,
            &mut scratch,
        )
        .unwrap();
        assert!((b[1] / b[0] - 1.0).abs() < 1e-9, "ratio {}", b[1] / b[0]);
        assert!((b[0] + b[1] - 1.0).abs() < 1e-14);
    }

    /// A halo whose other side holds fixed values (so that its Gamma stays put while this
    /// side's changes).
    struct FixedHalo;

    impl Halo for FixedHalo {
        fn exchange(&mut self, _local: &[f64], remote: &mut [f64]) {
            for (i, r) in remote.iter_mut().enumerate() {
                *r = 0.25 + 1e-3 * (i % 5) as f64;
            }
        }
        fn reduce_max(&mut self, x: f64) -> f64 {
            x
        }
        fn reduce_min(&mut self, x: f64) -> f64 {
            x
        }
        fn reduce_max_in_place(&mut self, _values: &mut [f64]) {}
    }

    /// Gamma changes in a few cells from one call to the next (the regions' edges move): the
    /// conductances updated around them give the field of freshly built ones, to the bit, with
    /// and without processor faces, and also when so many cells change that the full pass runs.
    #[test]
    fn updated_conductances_equal_fresh_ones() {
        use super::super::halo::DiffusionMesh;
        let m = BoxMesh::new(12, 10, 8, 0.01);
        let topo = m.topology();
        let n = m.volumes.len();
        let processor_cells: Vec<i32> = (0..n as i32).filter(|c| c % 12 == 11).collect();
        let processor_coefficient = vec![0.01; processor_cells.len()];
        let with_processor = ProcessorFaces {
            cells: &processor_cells,
            coefficient: &processor_coefficient,
        };
        let mut rng = crate::test_util::SplitMix64::new(5);
        for processor in [ProcessorFaces::default(), with_processor] {
            let mesh = DiffusionMesh::new(&topo, &processor).unwrap();
            for form in [DiffusionForm::Paper, DiffusionForm::Conservative] {
                let mut kept = DiffusionScratch::new();
                let mut gamma: Vec<f64> =
                    (0..n).map(|c| if c % 7 < 3 { 1.0 } else { 1e-3 }).collect();
                let start: Vec<f64> = (0..n).map(|_| rng.unit()).collect();
                for round in 0..6 {
                    // Rounds 1-4 change a few cells (the update); round 5 a quarter (the full pass).
                    let changes = if round == 5 { n / 4 } else { 2 * round };
                    for _ in 0..changes {
                        let c = (rng.unit() * n as f64) as usize % n;
                        gamma[c] = if gamma[c] == 1.0 { 1e-3 } else { 1.0 };
                    }
                    if round == 3 {
                        let c = processor_cells[2] as usize; // a cell on a processor face
                        gamma[c] = if gamma[c] == 1.0 { 1e-3 } else { 1.0 };
                    }
                    let (mut a, mut b) = (start.clone(), start.clone());
                    let mut fresh = DiffusionScratch::new();
                    let run = |field: &mut [f64], scratch: &mut DiffusionScratch| {
                        diffuse(
                            &mesh.topology(),
                            &mesh.processor(),
                            Some(mesh.adjacency()),
                            &mut FixedHalo,
                            &gamma,
                            None,
                            form,
                            3e-4,
                            1,
                            field,
                            scratch,
                        )
                        .unwrap()
                    };
                    let steps = run(&mut a, &mut kept);
                    assert_eq!(steps, run(&mut b, &mut fresh));
                    let label = format!("{form:?}, {} processor faces", processor.len());
                    assert!(
                        a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                        "{label}, round {round}"
                    );
                    assert_eq!(kept.diagonal, fresh.diagonal, "{label}, round {round}");
                    let updated = (1..5).contains(&round);
                    assert_eq!(
                        !kept.changed_cells.is_empty(),
                        updated,
                        "{label}, round {round}"
                    );
                    // The grid's layout by axis: `paper`'s faces never change on one mesh, so
                    // it is laid once; `conservative`'s updates lay only the faces they
                    // rewrote, and the full pass of round 5 lays them all again.
                    let layouts = match (form, round) {
                        (DiffusionForm::Conservative, 5) => 2,
                        _ => 1,
                    };
                    assert_eq!(kept.grid.full_layouts(), layouts, "{label}, round {round}");
                }
            }
        }
    }

    /// The whole-mesh sweep gathered on an (i, j, k) grid (`tensor_grid.rs`) is the face
    /// sweep to the bit: both forms, a Gamma with jumps, a graded box (every face and cell its
    /// own coefficient and volume), a box one cell thick (two axes), serial and as a rank of a
    /// decomposed mesh (processor faces on two sides, so that corner cells have two), and four
    /// components at once (`smoothExchange`) against each component alone.
    #[test]
    fn grid_sweep_equals_the_face_sweep() {
        use super::super::halo::DiffusionMesh;
        let mut rng = crate::test_util::SplitMix64::new(17);
        let mut graded = BoxMesh::new(9, 7, 6, 0.01);
        for c in graded.coefficient.iter_mut() {
            *c *= rng.range(0.5, 2.0);
        }
        for v in graded.volumes.iter_mut() {
            *v *= rng.range(0.5, 2.0);
        }
        for m in [
            BoxMesh::new(11, 9, 8, 0.01),
            graded,
            BoxMesh::new(13, 10, 1, 0.01),
        ] {
            let topo = m.topology();
            let n = m.volumes.len();
            let (processor_cells, processor_coefficient) = x_and_z_processor_faces(&m, &mut rng);
            let decomposed = ProcessorFaces {
                cells: &processor_cells,
                coefficient: &processor_coefficient,
            };
            let gamma: Vec<f64> = (0..n)
                .map(|_| if rng.unit() < 0.6 { 1.0 } else { 1e-3 })
                .collect();
            // Dense enough that the plan sweeps the whole mesh.
            let start: Vec<[f64; 4]> = (0..n)
                .map(|_| [rng.unit(), rng.range(-1.0, 1.0), 0.0, rng.unit() * 1e-9])
                .collect();
            let support: Vec<f64> = start.iter().map(|e| e[0] + 1.0).collect();
            for processor in [ProcessorFaces::default(), decomposed] {
                let mesh = DiffusionMesh::new(&topo, &processor).unwrap();
                assert!(mesh.adjacency().grid().is_some(), "{:?}", m.dims);
                for form in [DiffusionForm::Paper, DiffusionForm::Conservative] {
                    let label =
                        format!("{:?} {form:?}, {} processor faces", m.dims, processor.len());
                    let mut together = start.clone();
                    let mut scratch = DiffusionScratch::new();
                    let plan = plan_diffusion(
                        &mesh.topology(),
                        &mesh.processor(),
                        Some(mesh.adjacency()),
                        &mut FixedHalo,
                        &gamma,
                        None,
                        form,
                        4e-4,
                        1,
                        &support,
                        &mut scratch,
                    )
                    .unwrap();
                    assert!(!plan.local && !plan.composed && plan.steps > 5, "{label}");
                    run_diffusion(
                        &mesh.processor(),
                        Some(mesh.adjacency()),
                        &mut FixedHalo,
                        &gamma,
                        plan,
                        &mut together,
                        &mut scratch,
                    );
                    // The rates are left at zero for the next call, whichever sweep it takes.
                    assert!(scratch.rate.iter().all(|&r| r == 0.0), "{label}");
                    // One component of `start`, diffused with or without the cell rows (the
                    // grid needs them).
                    let one = |j: usize, rows, scratch: &mut DiffusionScratch| {
                        let mut field: Vec<f64> = start.iter().map(|e| e[j]).collect();
                        let steps = diffuse(
                            &topo,
                            &processor,
                            rows,
                            &mut FixedHalo,
                            &gamma,
                            None,
                            form,
                            4e-4,
                            1,
                            &mut field,
                            scratch,
                        )
                        .unwrap();
                        (field, steps)
                    };
                    for j in 0..4 {
                        // The face sweep: no cell rows, so no grid.
                        let (alone, steps) = one(j, None, &mut DiffusionScratch::new());
                        assert_eq!(steps, plan.steps, "{label}");
                        // One component on the grid too, with the scratch of the four-component
                        // sweep, whose buffers are made anew for the other layout (component 2
                        // is zero, so it is not swept).
                        let (on_grid, _) = one(j, Some(mesh.adjacency()), &mut scratch);
                        for (c, (four, (a, g))) in
                            together.iter().zip(alone.iter().zip(&on_grid)).enumerate()
                        {
                            let label = format!("{label}, component {j}, cell {c}");
                            assert_eq!(four[j].to_bits(), a.to_bits(), "{label}");
                            assert_eq!(g.to_bits(), a.to_bits(), "{label}, alone on the grid");
                        }
                    }
                }
            }
        }
    }

    /// Processor faces on the +x side of a box, then, where there is a third axis, on the -z
    /// side (the cells of the edge between them have one on each), with random coefficients;
    /// FixedHalo's remote values repeat every 5 faces, so the count is a multiple of 5 (then
    /// each component sees the same values alone as in a block of four).
    fn x_and_z_processor_faces(
        m: &BoxMesh,
        rng: &mut crate::test_util::SplitMix64,
    ) -> (Vec<i32>, Vec<f64>) {
        let (n, nx, nz) = (m.volumes.len(), m.dims[0], m.dims[2]);
        let mut cells: Vec<i32> = (0..n)
            .filter(|&c| c % nx == nx - 1)
            .chain((0..n).filter(|&c| nz > 1 && c < n / nz))
            .map(|c| c as i32)
            .collect();
        cells.truncate(cells.len() / 5 * 5);
        let coefficient = cells.iter().map(|_| rng.range(0.005, 0.02)).collect();
        (cells, coefficient)
    }

    /// A uniform grid with Gamma = 1 everywhere takes the uniform sweep (ghost walls, one
    /// conductance), with `conservative` and `paper`: one and four components equal the face
    /// sweep to round-off (1e-14 of the
    /// largest value), conserve the volume and keep the field non-negative, also with two cells
    /// along an axis (no cell with six faces). A Gamma changed in one cell on the same scratch
    /// (the conductances updated, not laid anew), a mesh with one cell of another volume, or
    /// one with a single layer of cells is swept as before, the face sweep's bits.
    #[test]
    fn uniform_sweep_equals_the_face_sweep_to_round_off() {
        use super::super::halo::DiffusionMesh;
        let mut rng = crate::test_util::SplitMix64::new(29);
        let mut unequal = BoxMesh::new(6, 5, 4, 0.01);
        unequal.volumes[7] *= 1.5;
        let cases = [
            (BoxMesh::new(11, 9, 8, 0.01), true),
            (BoxMesh::new(2, 3, 2, 0.01), true),
            (BoxMesh::new(7, 2, 5, 0.01), true),
            (unequal, false),
            (BoxMesh::new(8, 6, 1, 0.01), false),
        ];
        for (form, (m, uniform)) in [DiffusionForm::Conservative, DiffusionForm::Paper]
            .into_iter()
            .flat_map(|form| cases.iter().map(move |case| (form, case)))
        {
            let uniform = *uniform;
            let topo = m.topology();
            let n = m.volumes.len();
            let mesh = DiffusionMesh::new(&topo, &ProcessorFaces::default()).unwrap();
            let label = format!("{:?} {form:?}", m.dims);
            let ones = vec![1.0; n];
            let start: Vec<[f64; 4]> = (0..n)
                .map(|_| [rng.unit(), rng.unit() * 3.0, rng.unit() * 1e-9, 0.5])
                .collect();
            let component = |j: usize| start.iter().map(|e| e[j]).collect::<Vec<f64>>();
            let sweep = |rows, gamma: &[f64], field: &mut Vec<f64>, scratch: &mut _| {
                diffuse(
                    &topo,
                    &ProcessorFaces::default(),
                    rows,
                    &mut SerialHalo,
                    gamma,
                    None,
                    form,
                    3e-4,
                    1,
                    field,
                    scratch,
                )
                .unwrap()
            };
            let mut scratch = DiffusionScratch::new();
            let mut four = start.clone();
            let plan = plan_diffusion(
                &topo,
                &ProcessorFaces::default(),
                Some(mesh.adjacency()),
                &mut SerialHalo,
                &ones,
                None,
                form,
                3e-4,
                1,
                &component(0),
                &mut scratch,
            )
            .unwrap();
            assert!(!plan.local && !plan.composed && plan.steps > 3, "{label}");
            run_diffusion(
                &ProcessorFaces::default(),
                Some(mesh.adjacency()),
                &mut SerialHalo,
                &ones,
                plan,
                &mut four,
                &mut scratch,
            );
            assert_eq!(scratch.uniform_sweeps() == 1, uniform, "{label}");
            for j in [0, 1, 2, 3] {
                let mut faces = component(j);
                sweep(None, &ones, &mut faces, &mut DiffusionScratch::new());
                let mut grid = component(j);
                sweep(Some(mesh.adjacency()), &ones, &mut grid, &mut scratch);
                // The scratch grown for four components gives a fresh one's bits: what the
                // longer layout left in its buffers reaches no cell.
                let mut fresh = component(j);
                sweep(
                    Some(mesh.adjacency()),
                    &ones,
                    &mut fresh,
                    &mut DiffusionScratch::new(),
                );
                assert!(
                    grid.iter()
                        .zip(&fresh)
                        .all(|(g, f)| g.to_bits() == f.to_bits()),
                    "{label}, {j}: reused scratch"
                );
                let largest = faces.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
                let (before, after) = (total(&component(j), &m.volumes), total(&grid, &m.volumes));
                assert!((after - before).abs() <= 1e-13 * before, "{label}, {j}");
                for (c, (f, g)) in faces.iter().zip(&grid).enumerate() {
                    let label = format!("{label}, component {j}, cell {c}");
                    assert!(*g >= 0.0, "{label}");
                    assert!((four[c][j] - g).abs() <= 1e-14 * largest, "{label}, four");
                    if uniform {
                        assert!((f - g).abs() <= 1e-14 * largest, "{label}: {f} vs {g}");
                    } else {
                        assert_eq!(f.to_bits(), g.to_bits(), "{label}");
                    }
                }
            }
            assert_eq!(scratch.uniform_sweeps(), if uniform { 5 } else { 0 });
            // One cell of Gamma 1e-3, the conductances updated around it: the general sweep,
            // or with `conservative` the plane-wise one where a plane away from that cell's
            // keeps one conductance (not with two planes, both touching it), which equals the
            // face sweep to round-off.
            let mut gamma = ones.clone();
            gamma[n / 2] = 1e-3;
            let mut updated = component(1);
            sweep(Some(mesh.adjacency()), &gamma, &mut updated, &mut scratch);
            let mut faces = component(1);
            sweep(None, &gamma, &mut faces, &mut DiffusionScratch::new());
            let planes = uniform && form == DiffusionForm::Conservative && m.dims[2] > 2;
            let largest = faces.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            for (f, u) in faces.iter().zip(&updated) {
                if planes {
                    assert!((f - u).abs() <= 1e-14 * largest, "{label}, Gamma changed");
                } else {
                    assert_eq!(f.to_bits(), u.to_bits(), "{label}, Gamma changed");
                }
            }
            assert_eq!(scratch.uniform_sweeps(), if uniform { 5 } else { 0 });
            assert_eq!(scratch.plane_sweeps(), u64::from(planes), "{label}");
        }
    }

    /// A bed in a box: Gamma 1 in the lower planes, 1e-3 in the upper ones and in one cell of
    /// the bed. The planes of one conductance take the uniform update and the others (about
    /// the jump and the odd cell) the general one; one and four components equal the face
    /// sweep to round-off, conserve the volume and stay non-negative. The test fails when a
    /// plane of several conductances is taken as uniform (the classification ignores the z
    /// faces below a plane), or when a general plane reads a neighbour off by one row.
    /// `conservative` over `field` face by face (no cell rows, a fresh scratch, tau 3e-4, one
    /// sub-step at least): the reference the grid sweeps are held to.
    fn face_sweep(
        topo: &MeshTopology,
        processor: &ProcessorFaces,
        halo: &mut dyn Halo,
        gamma: &[f64],
        field: &mut [f64],
    ) {
        diffuse(
            topo,
            processor,
            None,
            halo,
            gamma,
            None,
            DiffusionForm::Conservative,
            3e-4,
            1,
            field,
            &mut DiffusionScratch::new(),
        )
        .unwrap();
    }

    #[test]
    fn plane_sweep_equals_the_face_sweep_to_round_off() {
        use super::super::halo::DiffusionMesh;
        let mut rng = crate::test_util::SplitMix64::new(41);
        for m in [BoxMesh::new(9, 7, 10, 0.01), BoxMesh::new(2, 3, 4, 0.01)] {
            let [nx, ny, nz] = m.dims;
            let topo = m.topology();
            let n = m.volumes.len();
            let mesh = DiffusionMesh::new(&topo, &ProcessorFaces::default()).unwrap();
            let mut gamma: Vec<f64> = (0..n)
                .map(|c| if c / (nx * ny) < nz / 2 { 1.0 } else { 1e-3 })
                .collect();
            gamma[nx * ny + nx + 1] = 1e-3;
            let start: Vec<[f64; 4]> = (0..n)
                .map(|_| [rng.unit(), rng.unit() * 3.0, 0.5, rng.unit() * 1e-9])
                .collect();
            let component = |j: usize| start.iter().map(|e| e[j]).collect::<Vec<f64>>();
            let mut scratch = DiffusionScratch::new();
            let plan = plan_diffusion(
                &topo,
                &ProcessorFaces::default(),
                Some(mesh.adjacency()),
                &mut SerialHalo,
                &gamma,
                None,
                DiffusionForm::Conservative,
                3e-4,
                1,
                &component(0),
                &mut scratch,
            )
            .unwrap();
            assert!(!plan.local && !plan.composed && plan.steps > 3);
            let mut four = start.clone();
            run_diffusion(
                &ProcessorFaces::default(),
                Some(mesh.adjacency()),
                &mut SerialHalo,
                &gamma,
                plan,
                &mut four,
                &mut scratch,
            );
            assert_eq!((scratch.plane_sweeps(), scratch.uniform_sweeps()), (1, 0));
            for j in 0..4 {
                let mut faces = component(j);
                face_sweep(
                    &topo,
                    &ProcessorFaces::default(),
                    &mut SerialHalo,
                    &gamma,
                    &mut faces,
                );
                let largest = faces.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
                let (before, after) = (
                    total(&component(j), &m.volumes),
                    total(&four.iter().map(|e| e[j]).collect::<Vec<_>>(), &m.volumes),
                );
                assert!((after - before).abs() <= 1e-13 * before, "{:?} {j}", m.dims);
                for (c, f) in faces.iter().enumerate() {
                    let g = four[c][j];
                    assert!(g >= 0.0);
                    assert!(
                        (f - g).abs() <= 1e-14 * largest,
                        "{:?}, component {j}, cell {c}: {f} vs {g}",
                        m.dims
                    );
                }
            }
        }
    }

    /// A rank of a decomposed uniform box with Gamma = 1 everywhere takes the uniform sweep
    /// too: the processor faces (on the +x side and the -z side, so that the cells of the edge
    /// between them have two) add their fluxes after the internal sums, and the field, one and
    /// four components, equals the face sweep with the same processor faces to round-off. A
    /// ghost the processor cells face left stale makes it fail. A bed on that rank (Gamma 1 in
    /// the lower planes, 1e-3 above) takes the plane-wise sweep, to round-off too.
    #[test]
    fn uniform_sweep_with_processor_faces_equals_the_face_sweep() {
        use super::super::halo::DiffusionMesh;
        let mut rng = crate::test_util::SplitMix64::new(37);
        let m = BoxMesh::new(9, 7, 6, 0.01);
        let (topo, n) = (m.topology(), m.volumes.len());
        let (processor_cells, processor_coefficient) = x_and_z_processor_faces(&m, &mut rng);
        let processor = ProcessorFaces {
            cells: &processor_cells,
            coefficient: &processor_coefficient,
        };
        let mesh = DiffusionMesh::new(&topo, &processor).unwrap();
        let ones = vec![1.0; n];
        let start: Vec<[f64; 4]> = (0..n)
            .map(|_| [rng.unit(), rng.unit() * 2.0, 0.5, rng.range(-1.0, 1.0)])
            .collect();
        let support: Vec<f64> = start.iter().map(|e| e[0] + 1.0).collect();
        let bed: Vec<f64> = (0..n)
            .map(|c| if c / (9 * 7) < 3 { 1.0 } else { 1e-3 })
            .collect();
        for (gamma, planes) in [(&ones, false), (&bed, true)] {
            let mut scratch = DiffusionScratch::new();
            let plan = plan_diffusion(
                &topo,
                &processor,
                Some(mesh.adjacency()),
                &mut FixedHalo,
                gamma,
                None,
                DiffusionForm::Conservative,
                3e-4,
                1,
                &support,
                &mut scratch,
            )
            .unwrap();
            assert!(!plan.local && !plan.composed && plan.steps > 3);
            let mut four = start.clone();
            run_diffusion(
                &processor,
                Some(mesh.adjacency()),
                &mut FixedHalo,
                gamma,
                plan,
                &mut four,
                &mut scratch,
            );
            assert_eq!(
                (scratch.uniform_sweeps(), scratch.plane_sweeps()),
                if planes { (0, 1) } else { (1, 0) }
            );
            assert!(scratch.rate.iter().all(|&r| r == 0.0));
            for j in [0, 1, 2, 3] {
                let mut faces: Vec<f64> = start.iter().map(|e| e[j]).collect();
                face_sweep(&topo, &processor, &mut FixedHalo, gamma, &mut faces);
                let largest = faces.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
                for (c, (f, g)) in faces.iter().zip(&four).enumerate() {
                    assert!(
                        (f - g[j]).abs() <= 1e-14 * largest,
                        "component {j}, cell {c}: {f} vs {}",
                        g[j]
                    );
                }
            }
        }
    }

    /// The narrow band kept from call to call (its reach, and the packed face rows) follows
    /// every change: the same support and Gamma, Gamma changed in a few cells, the support moved
    /// by one cell, and both; each call gives a fresh scratch's field to the bit.
    #[test]
    fn kept_narrow_band_follows_support_and_gamma() {
        use super::super::halo::DiffusionMesh;
        let m = BoxMesh::new(30, 30, 30, 0.01);
        let topo = m.topology();
        let n = m.volumes.len();
        let mesh = DiffusionMesh::new(&topo, &ProcessorFaces::default()).unwrap();
        let cell = |i: usize, j: usize, k: usize| i + 30 * (j + 30 * k);
        for form in [DiffusionForm::Paper, DiffusionForm::Conservative] {
            let mut kept = DiffusionScratch::new();
            let mut gamma = vec![1.0; n];
            for (round, (seed, flip)) in [
                (15, None),
                (15, None),
                (15, Some(14)),
                (16, None),
                (17, Some(16)),
            ]
            .into_iter()
            .enumerate()
            {
                if let Some(i) = flip {
                    for j in 13..17 {
                        gamma[cell(i, j, 15)] = 1e-3;
                    }
                }
                let mut start = vec![0.0; n];
                start[cell(seed, 15, 15)] = 0.4;
                start[cell(seed, 16, 15)] = 0.2;
                let (mut a, mut b) = (start.clone(), start);
                let run = |field: &mut [f64], scratch: &mut DiffusionScratch| {
                    let plan = diffuse(
                        &mesh.topology(),
                        &mesh.processor(),
                        Some(mesh.adjacency()),
                        &mut SerialHalo,
                        &gamma,
                        None,
                        form,
                        2e-4,
                        1,
                        field,
                        scratch,
                    );
                    plan.unwrap()
                };
                kept.set_sweep_only(true);
                let mut fresh = DiffusionScratch::new();
                fresh.set_sweep_only(true);
                let steps = run(&mut a, &mut kept);
                assert_eq!(steps, run(&mut b, &mut fresh));
                assert!(
                    kept.rows_of.is_some(),
                    "round {round}: the narrow band is used"
                );
                assert!(
                    a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                    "{form:?}, round {round}"
                );
                assert!(a.iter().filter(|&&x| x > 0.0).count() > 100);
            }
        }
    }

    /// Plans and sweeps `field` on `mesh` with `scratch`; returns whether it was composed from
    /// unit responses.
    fn plan_and_run(
        mesh: &super::super::halo::DiffusionMesh,
        gamma: &[f64],
        form: DiffusionForm,
        tau: f64,
        field: &mut [f64],
        scratch: &mut DiffusionScratch,
    ) -> bool {
        let plan = plan_diffusion(
            &mesh.topology(),
            &mesh.processor(),
            Some(mesh.adjacency()),
            &mut SerialHalo,
            gamma,
            None,
            form,
            tau,
            1,
            field,
            scratch,
        )
        .unwrap();
        let field = field.as_chunks_mut::<1>().0;
        run_diffusion(
            &mesh.processor(),
            Some(mesh.adjacency()),
            &mut SerialHalo,
            gamma,
            plan,
            field,
            scratch,
        );
        plan.composed()
    }

    /// A field with a few non-zero cells apart is composed from the unit responses of its
    /// cells: a unit field gives the sweep's result to the bit, any other the sweep's to
    /// round-off, with the total conserved and no negative value; the result does not depend on
    /// what the kept responses were, and follows a change of Gamma and of the cells.
    #[test]
    fn composed_diffusion_equals_the_sweep() {
        use super::super::halo::DiffusionMesh;
        let m = BoxMesh::new(30, 30, 30, 0.01);
        let topo = m.topology();
        let n = m.volumes.len();
        let mesh = DiffusionMesh::new(&topo, &ProcessorFaces::default()).unwrap();
        let cell = |i: usize, j: usize, k: usize| i + 30 * (j + 30 * k);
        let apart = [
            (cell(8, 15, 15), 0.4),
            (cell(22, 15, 15), 0.2),
            (cell(15, 8, 22), 0.3),
        ];
        // (non-zero cells and their values, Gamma lowered near x = i before the round)
        type Round<'a> = (&'a [(usize, f64)], Option<usize>);
        let rounds: [Round; 6] = [
            (&[(cell(15, 15, 15), 1.0)], None),
            (&[(cell(15, 15, 15), 0.37)], None),
            (&apart, None),
            (&apart, Some(12)),
            (&[(cell(1, 2, 1), 0.5)], None),
            (&[(cell(16, 15, 15), 0.25)], Some(17)),
        ];
        for form in [DiffusionForm::Paper, DiffusionForm::Conservative] {
            let mut kept = DiffusionScratch::new();
            let mut gamma: Vec<f64> = (0..n)
                .map(|c| if c % 11 == 0 { 1e-3 } else { 1.0 })
                .collect();
            for (round, &(cells, flip)) in rounds.iter().enumerate() {
                if let Some(i) = flip {
                    for j in 13..17 {
                        gamma[cell(i, j, 15)] = 1e-3;
                    }
                }
                let mut start = vec![0.0; n];
                for &(c, v) in cells {
                    start[c] = v;
                }
                let label = format!("{form:?}, round {round}");
                let (mut composed, mut again, mut swept) =
                    (start.clone(), start.clone(), start.clone());
                assert!(
                    plan_and_run(&mesh, &gamma, form, 2e-4, &mut composed, &mut kept),
                    "{label}"
                );
                assert!(plan_and_run(
                    &mesh,
                    &gamma,
                    form,
                    2e-4,
                    &mut again,
                    &mut DiffusionScratch::new()
                ));
                let mut sweep_only = DiffusionScratch::new();
                sweep_only.set_sweep_only(true);
                assert!(!plan_and_run(
                    &mesh,
                    &gamma,
                    form,
                    2e-4,
                    &mut swept,
                    &mut sweep_only
                ));
                assert!(
                    composed
                        .iter()
                        .zip(&again)
                        .all(|(x, y)| x.to_bits() == y.to_bits()),
                    "{label}: the kept responses changed the result"
                );
                let largest = swept.iter().fold(0.0_f64, |a, &x| a.max(x.abs()));
                let worst = composed
                    .iter()
                    .zip(&swept)
                    .fold(0.0_f64, |a, (x, y)| a.max((x - y).abs()));
                assert!(worst <= 1e-14 * largest, "{label}: {worst:e} off the sweep");
                if round == 0 {
                    assert!(composed
                        .iter()
                        .zip(&swept)
                        .all(|(x, y)| x.to_bits() == y.to_bits()));
                }
                let before = total(&start, &m.volumes);
                let error = (total(&composed, &m.volumes) - before).abs() / before;
                assert!(error <= 1e-14, "{label}: volume off by {error:e}");
                assert!(composed.iter().all(|&x| x >= 0.0), "{label}");
                assert!(
                    composed.iter().filter(|&&x| x > 0.0).count() > 100,
                    "{label}"
                );
            }
        }
    }

    /// Seeds that crowd together (their reaches overlap) are swept together; a single seed is
    /// always composed, even in a corner where its reach is an eighth of the octahedron.
    #[test]
    fn crowded_seeds_are_swept() {
        use super::super::halo::DiffusionMesh;
        let m = BoxMesh::new(30, 30, 30, 0.01);
        let n = m.volumes.len();
        let mesh = DiffusionMesh::new(&m.topology(), &ProcessorFaces::default()).unwrap();
        let gamma = vec![1.0; n];
        let mut row = vec![0.0; n];
        for i in 10..20 {
            row[m.cell(i, 15, 15)] = 0.1;
        }
        let mut corner = vec![0.0; n];
        corner[m.cell(0, 0, 0)] = 0.3;
        let form = DiffusionForm::Conservative;
        let mut scratch = DiffusionScratch::new();
        assert!(!plan_and_run(
            &mesh,
            &gamma,
            form,
            2e-4,
            &mut row,
            &mut scratch
        ));
        assert!(plan_and_run(
            &mesh,
            &gamma,
            form,
            2e-4,
            &mut corner,
            &mut scratch
        ));
    }

    #[test]
    fn rejects_bad_arguments_and_stiff_requests() {
        let m = BoxMesh::new(3, 1, 1, 1.0);
        let topo = m.topology();
        let g = [1.0; 3];
        let mut s = DiffusionScratch::new();
        let mut a = [1.0, 0.0, 0.0];
        let form = DiffusionForm::Conservative;
        assert!(smooth_field(&topo, &g, form, -1.0, 1, &mut a, &mut s).is_err());
        assert!(smooth_field(&topo, &g, form, 1.0, 0, &mut a, &mut s).is_err());
        assert!(smooth_field(&topo, &[1.0, 0.0, 1.0], form, 1.0, 1, &mut a, &mut s).is_err());
        assert!(matches!(
            smooth_field(&topo, &g, form, 1e6, 1, &mut a, &mut s),
            Err(CouplingError::TooManySubsteps { .. })
        ));
        assert_eq!(a, [1.0, 0.0, 0.0]);
        assert_eq!(smooth_field(&topo, &g, form, 0.0, 1, &mut a, &mut s), Ok(0));
    }
}
