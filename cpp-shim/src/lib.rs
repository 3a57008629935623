//! The cxx bridge: the only place where Rust meets C++.
//!
//! The bridge module only declares; the logic lives in `coupling-core`. Bulk data crosses as slices
//! without copies: OpenFOAM's `vectorField` and LIGGGHTS' `double**` per-atom arrays are both
//! contiguous `x0 y0 z0 x1 y1 z1 ...` runs of `f64`, which [`vectors`] views as `&[[f64; 3]]`.
//! Every function the C++ side calls returns `Result` and runs inside a panic guard, so a bug turns
//! into a C++ exception (and an OpenFOAM `FatalError`) instead of aborting across the boundary.

mod diagnostics_bridge;
mod fields;
mod force_set;
mod guard;
mod interpolation;
mod voidage;

pub use fields::{new_convective_acceleration, ConvectiveAcceleration};
pub use force_set::{new_force_set, ForceSet};
pub use interpolation::{
    new_size_weighted, size_weighted_partial_width, SizeWeightedInterpolation,
};
pub use voidage::{
    divided_satellite_offsets, new_centre_voidage, new_diffusion_voidage, new_divided_voidage,
    Voidage,
};

use coupling_core::error::CouplingError;

#[cxx::bridge(namespace = "coupling")]
// The face-field calls take one slice per array (no struct of slices across the bridge).
#[allow(clippy::too_many_arguments)]
pub mod ffi {
    /// Totals of one voidage evaluation on this MPI rank (SI units).
    #[derive(Debug, Clone, Copy, Default)]
    pub struct VoidageSummary {
        /// Volume of the particles located on this rank, m^3.
        particle_volume: f64,
        /// Solid volume that did not fit under `alphaMin`, m^3 (reported, never silently lost).
        clipped_volume: f64,
        /// Cells where the solid fraction was clipped.
        clipped_cells: usize,
        /// Largest solid fraction before clipping.
        max_solid_fraction: f64,
        /// Particles located on this rank.
        located: usize,
        /// Explicit diffusion sub-steps taken (summed over the classes of `perClass`; 0 for the
        /// models that do not diffuse, or when no particle is coarse).
        substeps: usize,
    }

    /// Which fluid fields the enabled force models read, so the C++ side computes only those.
    #[derive(Debug, Clone, Copy, Default)]
    pub struct ForceNeeds {
        pressure_gradient: bool,
        fluid_acceleration: bool,
    }

    /// Per-step sums of the particle forces on this rank, N.
    #[derive(Debug, Clone, Copy, Default)]
    pub struct ForceSummary {
        drag: [f64; 3],
        total: [f64; 3],
        /// Force whose reaction the fluid receives, N: drag plus explicit exchange.
        exchanged: [f64; 3],
    }

    unsafe extern "C++" {
        include!("haloExchange.h");

        /// Communication across processor boundaries, implemented by the OpenFOAM side.
        type HaloExchange;
        fn exchange(self: Pin<&mut HaloExchange>, local: &[f64], remote: &mut [f64]);
        fn reduce_max(self: Pin<&mut HaloExchange>, x: f64) -> f64;
        fn reduce_min(self: Pin<&mut HaloExchange>, x: f64) -> f64;
        fn reduce_max_in_place(self: Pin<&mut HaloExchange>, values: &mut [f64]);
    }

    extern "Rust" {
        /// A voidage (fluid fraction) model with its scratch memory.
        type Voidage;
        /// Particle centroid method (CFDEM `centre`), alpha_f bounded below by `alpha_min`.
        fn new_centre_voidage(alpha_min: f64) -> Result<Box<Voidage>>;
        /// Fills `fluid_fraction` (per cell) and `particle_fluid_fraction` (per particle).
        #[allow(clippy::too_many_arguments)]
        fn compute(
            self: &mut Voidage,
            positions: &[f64],
            radii: &[f64],
            cells: &[i32],
            cell_centres: &[f64],
            cell_volumes: &[f64],
            fluid_fraction: &mut [f64],
            particle_fluid_fraction: &mut [f64],
        ) -> Result<VoidageSummary>;

        /// Diffusion voidage (paper eq 13-15) on this rank's mesh, copied and checked once:
        /// internal faces (owner, neighbour, |S_f|/|d_PN|), cell volumes and sizes V^(1/3), and
        /// the processor faces (cell, |S_f|/|d_PN|) in the order the halo exchange uses.
        #[allow(clippy::too_many_arguments)]
        fn new_diffusion_voidage(
            alpha_min: f64,
            bandwidth: f64,
            size_ratio_threshold: f64,
            diffusion_steps: i64,
            form: &str,
            owner: &[i32],
            neighbour: &[i32],
            face_coefficient: &[f64],
            cell_volumes: &[f64],
            cell_size: &[f64],
            processor_cells: &[i32],
            processor_coefficient: &[f64],
        ) -> Result<Box<Voidage>>;
        /// Diffusion voidage step on the mesh given at construction (collective in parallel).
        #[allow(clippy::too_many_arguments)]
        fn compute_on_mesh(
            self: &mut Voidage,
            positions: &[f64],
            radii: &[f64],
            cells: &[i32],
            halo: Pin<&mut HaloExchange>,
            fluid_fraction: &mut [f64],
            particle_fluid_fraction: &mut [f64],
        ) -> Result<VoidageSummary>;
        /// The last step's diffusion applied to Ksl (kg/(m^3 s)) and Us (m/s), conserving
        /// sum V Ksl and sum V Ksl Us; returns the sub-steps per field (0: nothing to smooth).
        fn smooth_exchange(
            self: &mut Voidage,
            halo: Pin<&mut HaloExchange>,
            ksl: &mut [f64],
            us: &mut [f64],
        ) -> Result<usize>;

        /// How the diffusion's whole-mesh sweeps go on this rank's mesh (empty for the other
        /// models), for the solver log.
        fn diffusion_sweeps(self: &Voidage) -> String;

        /// Divided voidage (29 satellite points per particle).
        fn new_divided_voidage(alpha_min: f64) -> Result<Box<Voidage>>;
        /// Satellite offsets in particle radii, 3 x 29 values.
        fn divided_satellite_offsets() -> Vec<f64>;
        /// Divided voidage step: `satellite_cells` (29 per slot, -1: not in this rank's mesh),
        /// `found` (per slot: points located on any rank; empty in serial).
        #[allow(clippy::too_many_arguments)]
        fn compute_divided(
            self: &mut Voidage,
            positions: &[f64],
            radii: &[f64],
            cells: &[i32],
            cell_volumes: &[f64],
            satellite_cells: &[i32],
            found: &[i32],
            fluid_fraction: &mut [f64],
            particle_fluid_fraction: &mut [f64],
        ) -> Result<VoidageSummary>;

        /// Size-weighted interpolation (paper eq 16-17) with its cell-centre index.
        type SizeWeightedInterpolation;
        fn new_size_weighted(cell_centres: &[f64]) -> Result<Box<SizeWeightedInterpolation>>;
        /// Values per slot of the partial sums.
        fn size_weighted_partial_width() -> usize;
        /// Per-slot partial sums over this rank's cells (to be summed over the ranks) of up to
        /// three vector fields at once (`second`, `third` empty if not needed), slot-major;
        /// the search is reused while positions and radii are those of the previous call.
        fn partial_sums(
            self: &mut SizeWeightedInterpolation,
            positions: &[f64],
            radii: &[f64],
            cells: &[i32],
            first: &[f64],
            second: &[f64],
            third: &[f64],
            partial: &mut [f64],
        ) -> Result<()>;
        /// Values of those fields at the slots hosted here from the summed partial sums (zero
        /// elsewhere), each into its output.
        fn finish(
            self: &SizeWeightedInterpolation,
            positions: &[f64],
            radii: &[f64],
            cells: &[i32],
            first: &[f64],
            second: &[f64],
            third: &[f64],
            partial: &[f64],
            first_out: &mut [f64],
            second_out: &mut [f64],
            third_out: &mut [f64],
        ) -> Result<()>;
        /// Values of those fields at every slot with a host cell in one pass, for a rank that
        /// holds the whole mesh (serial): what `partial_sums` then `finish` give, to the bit.
        fn interpolate(
            self: &mut SizeWeightedInterpolation,
            positions: &[f64],
            radii: &[f64],
            cells: &[i32],
            first: &[f64],
            second: &[f64],
            third: &[f64],
            first_out: &mut [f64],
            second_out: &mut [f64],
            third_out: &mut [f64],
        ) -> Result<()>;

        /// The list of fluid force models with their per-particle scratch memory.
        type ForceSet;
        /// Fluid density (kg/m^3) and kinematic viscosity (m^2/s).
        fn new_force_set(density: f64, kinematic_viscosity: f64) -> Result<Box<ForceSet>>;
        fn add_ergun_wen_yu_drag(
            self: &mut ForceSet,
            switch_fraction: f64,
            newton_drag_coefficient: f64,
            blend_width: f64,
        ) -> Result<()>;
        fn add_pressure_gradient(self: &mut ForceSet);
        fn add_archimedes(self: &mut ForceSet, gravity: [f64; 3]) -> Result<()>;
        fn add_virtual_mass(self: &mut ForceSet, coefficient: f64) -> Result<()>;
        fn needs(self: &ForceSet) -> ForceNeeds;
        /// Forces on all particles (`force`, N, 3 per particle) and the implicit drag
        /// coefficients (kg/s). `kinematic_pressure_gradient` is grad(p/rho) in m/s^2.
        #[allow(clippy::too_many_arguments)]
        fn compute(
            self: &mut ForceSet,
            positions: &[f64],
            velocities: &[f64],
            radii: &[f64],
            cells: &[i32],
            fluid_velocity: &[f64],
            fluid_fraction: &[f64],
            kinematic_pressure_gradient: &[f64],
            fluid_acceleration: &[f64],
            dt: f64,
            force: &mut [f64],
        ) -> Result<ForceSummary>;
        /// For `fix couple/cfd/force/implicit`, in place: `force` (the last `compute`'s total,
        /// N) less the implicit part, `fluid_velocity` (u at the particles, m/s) to the
        /// velocity the implicit part relaxes to, `ksl` its coefficient (kg/s). `mixture`:
        /// linearised for a bed moving as a whole, else for the particle alone.
        fn split_for_implicit_drag(
            self: &ForceSet,
            mixture: bool,
            fluid_fraction: &[f64],
            velocities: &[f64],
            force: &mut [f64],
            fluid_velocity: &mut [f64],
            ksl: &mut [f64],
        ) -> Result<()>;
        /// Cell fields of the semi-implicit exchange from the last `compute`: Ksl (kg/(m^3 s)),
        /// Us (m/s) and the explicit source (N/m^3).
        #[allow(clippy::too_many_arguments)]
        fn exchange_fields(
            self: &ForceSet,
            velocities: &[f64],
            radii: &[f64],
            cells: &[i32],
            cell_volumes: &[f64],
            ksl: &mut [f64],
            us: &mut [f64],
            explicit_source: &mut [f64],
        ) -> Result<()>;
        /// sum_c V_c (Ksl_c (Us_c - U_c) + S_c), N: the momentum the fluid receives.
        fn fluid_momentum_source(
            cell_volumes: &[f64],
            ksl: &[f64],
            us: &[f64],
            fluid_velocity: &[f64],
            explicit_source: &[f64],
        ) -> Result<[f64; 3]>;

        /// Du/Dt of the fluid on the cells for the virtual-mass force; set up once per static
        /// mesh from the face addressing: internal faces (owner, neighbour, owner weight) and
        /// boundary faces (cell, owner weight: 0 on a plain patch, the patch weight on a
        /// coupled one).
        type ConvectiveAcceleration;
        fn new_convective_acceleration(
            owner: &[i32],
            neighbour: &[i32],
            weights: &[f64],
            boundary_cells: &[i32],
            boundary_weights: &[f64],
            cell_volumes: &[f64],
        ) -> Result<Box<ConvectiveAcceleration>>;
        /// Du/Dt = du/dt + (u . grad) u into `acceleration` (m/s^2, 3 per cell): phi the
        /// superficial face flux (m^3/s), alpha the fluid fraction, u the interstitial velocity,
        /// each with its boundary (patch) values. du/dt is (u - old_u)/dt when `old_u` is
        /// given (Euler), else `acceleration` holds it on entry (`old_u` empty).
        fn compute(
            self: &ConvectiveAcceleration,
            phi: &[f64],
            boundary_phi: &[f64],
            alpha: &[f64],
            boundary_alpha: &[f64],
            u: &[f64],
            boundary_u: &[f64],
            old_u: &[f64],
            inverse_time_step: f64,
            acceleration: &mut [f64],
        ) -> Result<()>;

        /// Total fluid force f + K (u_K - v) of the arrays of `fix couple/cfd/force/implicit`
        /// (force f, N; ksl K, kg/s; fluid_velocity u_K, m/s) at the particle velocities v, N.
        fn total_of_implicit_split(
            force: &[f64],
            ksl: &[f64],
            fluid_velocity: &[f64],
            velocities: &[f64],
            total: &mut [f64],
        ) -> Result<()>;

        /// Host-cell value of a cell vector field at each particle (zero off this rank).
        fn interpolate_cell_value_vector(
            cells: &[i32],
            field: &[f64],
            out: &mut [f64],
        ) -> Result<()>;
    }
}

/// Views a flat `x0 y0 z0 x1 ...` slice as vectors; `what` names it in the error.
pub(crate) fn vectors<'a>(
    what: &'static str,
    flat: &'a [f64],
) -> Result<&'a [[f64; 3]], CouplingError> {
    let (chunks, rest) = flat.as_chunks::<3>();
    if rest.is_empty() {
        Ok(chunks)
    } else {
        Err(CouplingError::LengthMismatch {
            what,
            expected: 3 * chunks.len() + 3,
            found: flat.len(),
        })
    }
}

/// Mutable twin of [`vectors`].
pub(crate) fn vectors_mut<'a>(
    what: &'static str,
    flat: &'a mut [f64],
) -> Result<&'a mut [[f64; 3]], CouplingError> {
    let len = flat.len();
    let (chunks, rest) = flat.as_chunks_mut::<3>();
    if rest.is_empty() {
        Ok(chunks)
    } else {
        Err(CouplingError::LengthMismatch {
            what,
            expected: 3 * chunks.len() + 3,
            found: len,
        })
    }
}

fn interpolate_cell_value_vector(
    cells: &[i32],
    field: &[f64],
    out: &mut [f64],
) -> Result<(), String> {
    guard::run(|| {
        let field = vectors("field", field)?;
        let out = vectors_mut("out", out)?;
        coupling_core::interpolation::cell_value_vector(cells, field, out)
    })
}

fn total_of_implicit_split(
    force: &[f64],
    ksl: &[f64],
    fluid_velocity: &[f64],
    velocities: &[f64],
    total: &mut [f64],
) -> Result<(), String> {
    guard::run(|| {
        coupling_core::forces::total_of_implicit_split(
            vectors("force", force)?,
            ksl,
            vectors("fluid velocity", fluid_velocity)?,
            vectors("velocities", velocities)?,
            vectors_mut("total", total)?,
        )
    })
}

fn fluid_momentum_source(
    cell_volumes: &[f64],
    ksl: &[f64],
    us: &[f64],
    fluid_velocity: &[f64],
    explicit_source: &[f64],
) -> Result<[f64; 3], String> {
    guard::run(|| {
        let no_centres: &[[f64; 3]] = &[];
        coupling_core::exchange::fluid_momentum_source(
            &coupling_core::mesh::MeshView::new(no_centres, cell_volumes)?,
            ksl,
            vectors("Us", us)?,
            vectors("U", fluid_velocity)?,
            vectors("explicit source", explicit_source)?,
        )
    })
}
