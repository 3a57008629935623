//! `diffusion`: PCM voidage smoothed by a pseudo-time diffusion for coarse particles
//! (paper eq 13-15, "virtual mass distribution function").

use super::bounding::{bound_and_report, pcm_solid_fraction, SOLID_FRACTION};
use super::halo::{CellFaces, DiffusionMesh, Halo, ProcessorFaces, SerialHalo};
use super::smoothing::{diffuse, plan_diffusion, run_diffusion};
pub use super::smoothing::{
    smooth_field, DiffusionForm, DiffusionScratch, MeshTopology, MAX_SUBSTEPS, STABILITY_SAFETY,
};
use super::tensor_grid::CoverScratch;
use super::VoidageReport;
use crate::error::{
    check_finite, check_finite3, check_len, check_open, first_non_finite, CouplingError, Result,
};
use crate::particles::ParticleView;

/// Gamma in cells where the field diffuses (near coarse particles).
pub const GAMMA_DIFFUSE: f64 = 1.0;
/// Gamma elsewhere: the field stays (almost) PCM.
pub const GAMMA_PCM: f64 = 1e-3;
/// Radius of the Gamma = 1 region around a coarse particle, in kernel standard deviations.
pub const REGION_SIGMAS: f64 = 3.0;
/// Diameters within this relative difference of the smallest diameter of a class join that class
/// (`perClass`; classes are formed from the sorted diameters, independent of the particle order).
pub const CLASS_TOLERANCE: f64 = 1e-6;
/// Largest `sizeRatioThreshold` accepted.
pub const MAX_SIZE_RATIO_THRESHOLD: f64 = 10.0;
/// Cap on the layers of one Gamma region (keeps the integer arithmetic far from overflow).
const MAX_LAYERS: f64 = (1u32 << 30) as f64;

/// One size class of `perClass`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SizeClass {
    diameter: f64,
    coarse: bool,
}

/// Diffusion voidage (paper eq 13-15) for particles as large as, or larger than, the cells.
///
/// Starting from the PCM solid fraction a = 1 - alpha_f of [`CentreVoidage`](super::CentreVoidage)
/// (before bounding), the field is diffused in pseudo-time tau (m^2) by [`smooth_field`]:
/// d a / d tau = laplacian(Gamma a) (`paper`, as printed) or div(Gamma grad a) (`conservative`),
/// up to tau = b^2 / 4, b = `bandwidth` * d. For Gamma = 1 this is the convolution of each
/// particle's volume with the heat kernel (4 pi tau)^(-3/2) exp(-r^2 / (4 tau)) (eq 14), of
/// standard deviation b / sqrt(2) per direction.
///
/// **Gamma (eq 15).** A particle is *coarse* if d / h_c >= `sizeRatioThreshold`, h_c the size of
/// its host cell. Gamma = 1 on the coarse particles' host cells and on their diffusion regions,
/// 0.001 elsewhere. The region of a coarse particle is every cell within
/// ceil(sqrt(3) * 3 sigma / h_c) face-neighbour layers of its host cell, sigma = sqrt(2 tau):
/// that octahedron of layers contains the ball of radius 3 sigma (97 % of the kernel's volume) on
/// a Cartesian mesh. Only internal (and processor) faces carry flux, so sum_c a_c V_c is
/// conserved to round-off.
///
/// **Bandwidth.** `paper` and `conservative` diffuse one field with the largest coarse diameter
/// (over all ranks); `perClass` diffuses each coarse size class with its own d. If no particle is
/// coarse the diffusion is skipped and the result is identical to `centre` (same cost).
///
/// **Parallel.** [`DiffusionVoidage::compute_on`] takes a [`DiffusionMesh`] with the processor
/// faces and a [`Halo`]: the largest coarse diameter, the size classes, the Gamma regions and the
/// stability limit are reduced over the ranks, and every sub-step exchanges the field across the
/// processor faces, so a decomposed run gives the serial field to round-off. Every rank must pass
/// the same particle list (all slots, host cell -1 where not on that rank), as the coupling does.
///
/// **Bounding.** The result is bounded to [alpha_min, 1]; the removed solid volume is reported.
///
/// | Property | Description | Type | Required | Default |
/// |---|---|---|---|---|
/// | `alphaMin` | lower bound of alpha_f | scalar in (0, 1) | yes | - |
/// | `bandwidth` | kernel bandwidth b / d, b = sqrt(4 tau) | scalar > 0 | no (C++ default) | - |
/// | `sizeRatioThreshold` | d / h_c from which a particle is coarse | scalar in (0, 10] | no | 0.2 |
/// | `diffusionSteps` | minimum number of explicit sub-steps | integer in [1, 10000] | no | 1 |
/// | `form` | `paper`, `conservative` or `perClass` ([`DiffusionForm`]) | word | no | `conservative` (C++ default) |
///
/// The struct owns its scratch memory (sized on first use, reused afterwards).
#[derive(Debug, Clone)]
pub struct DiffusionVoidage {
    alpha_min: f64,
    bandwidth: f64,
    size_ratio_threshold: f64,
    steps: usize,
    form: DiffusionForm,
    gamma: Vec<f64>,
    gamma_is_pcm: bool,
    reach: Vec<i32>,
    class_field: Vec<f64>,
    /// Ksl and the momentum density Ksl Us per cell, diffused together by `smoothExchange`.
    exchange: Vec<[f64; 4]>,
    class_of: Vec<usize>,
    classes: Vec<SizeClass>,
    class_flags: Vec<f64>,
    halo_local: Vec<f64>,
    halo_remote: Vec<f64>,
    buckets: Vec<Vec<u32>>,
    /// Host cells of the coarse particles of the call, in particle order: Gamma's seeds.
    seed_cells: Vec<u32>,
    /// The same for one size class of `perClass`.
    class_seed_cells: Vec<u32>,
    /// What `gamma` was made from, and its version.
    gamma_origin: GammaOrigin,
    /// `exchange` is zero in every cell (kept so by the composed `smoothExchange`).
    exchange_is_zero: bool,
    scratch: DiffusionScratch,
    last_tau: f64,
    last_substeps: usize,
}

impl DiffusionVoidage {
    /// Default `sizeRatioThreshold` (paper).
    pub const DEFAULT_SIZE_RATIO_THRESHOLD: f64 = 0.2;
    /// Default `diffusionSteps`.
    pub const DEFAULT_STEPS: usize = 1;

    /// # Errors
    /// [`CouplingError::OutOfRange`] naming `alphaMin` (0, 1), `bandwidth` (0, inf),
    /// `sizeRatioThreshold` (0, 10] or `diffusionSteps` [1, 10000].
    pub fn new(
        alpha_min: f64,
        bandwidth: f64,
        size_ratio_threshold: f64,
        steps: usize,
        form: DiffusionForm,
    ) -> Result<Self> {
        let alpha_min = check_open("alphaMin", alpha_min, 0.0, 1.0, "(0, 1)")?;
        let bandwidth = check_open("bandwidth", bandwidth, 0.0, f64::INFINITY, "(0, inf)")?;
        if !(size_ratio_threshold.is_finite()
            && size_ratio_threshold > 0.0
            && size_ratio_threshold <= MAX_SIZE_RATIO_THRESHOLD)
        {
            return Err(CouplingError::OutOfRange {
                key: "sizeRatioThreshold",
                value: size_ratio_threshold,
                valid: "(0, 10]",
            });
        }
        if steps == 0 || steps > MAX_SUBSTEPS {
            return Err(CouplingError::OutOfRange {
                key: "diffusionSteps",
                value: steps as f64,
                valid: "[1, 10000]",
            });
        }
        Ok(Self {
            alpha_min,
            bandwidth,
            size_ratio_threshold,
            steps,
            form,
            gamma: Vec::new(),
            gamma_is_pcm: false,
            reach: Vec::new(),
            class_field: Vec::new(),
            exchange: Vec::new(),
            class_of: Vec::new(),
            classes: Vec::new(),
            class_flags: Vec::new(),
            halo_local: Vec::new(),
            halo_remote: Vec::new(),
            buckets: Vec::new(),
            seed_cells: Vec::new(),
            class_seed_cells: Vec::new(),
            gamma_origin: GammaOrigin::default(),
            exchange_is_zero: false,
            scratch: DiffusionScratch::new(),
            last_tau: 0.0,
            last_substeps: 0,
        })
    }

    /// Lower bound of the fluid fraction.
    #[must_use]
    pub fn alpha_min(&self) -> f64 {
        self.alpha_min
    }

    /// Kernel bandwidth in particle diameters.
    #[must_use]
    pub fn bandwidth(&self) -> f64 {
        self.bandwidth
    }

    /// d / h_c from which a particle is coarse.
    #[must_use]
    pub fn size_ratio_threshold(&self) -> f64 {
        self.size_ratio_threshold
    }

    /// Minimum number of explicit sub-steps.
    #[must_use]
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Diffusion form.
    #[must_use]
    pub fn form(&self) -> DiffusionForm {
        self.form
    }

    /// Pseudo-time tau (m^2) of the last compute (the largest one for `perClass`); 0 if the
    /// diffusion was skipped.
    #[must_use]
    pub fn last_tau(&self) -> f64 {
        self.last_tau
    }

    /// Explicit sub-steps taken by the last compute (summed over classes).
    #[must_use]
    pub fn last_substeps(&self) -> usize {
        self.last_substeps
    }

    /// Gamma per cell of the last compute (for `perClass`: the union of all coarse regions);
    /// empty before the first call.
    #[must_use]
    pub fn gamma(&self) -> &[f64] {
        &self.gamma
    }

    /// Writes alpha_f of every cell into `fluid_fraction` (length n_cells) and the host-cell fluid
    /// fraction of every particle into `particle_fluid_fraction` (length n_particles; 1 for
    /// particles not on this rank). Serial; validates `topology` on every call.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`], [`CouplingError::InvalidCell`], the topology's errors,
    /// [`CouplingError::TooManySubsteps`], or [`CouplingError::NonFinite`] for a solid fraction
    /// that overflows (PCM or diffused; every rank returns it when the PCM field of one rank is
    /// non-finite); after the last two `fluid_fraction` holds unspecified values.
    pub fn compute(
        &mut self,
        particles: &ParticleView,
        topology: &MeshTopology,
        fluid_fraction: &mut [f64],
        particle_fluid_fraction: &mut [f64],
    ) -> Result<VoidageReport> {
        topology.validate()?;
        self.run(
            particles,
            topology,
            &ProcessorFaces::default(),
            None,
            &mut SerialHalo,
            fluid_fraction,
            particle_fluid_fraction,
        )
    }

    /// [`DiffusionVoidage::compute`] on one rank of a (possibly) decomposed mesh, validated once
    /// at construction of `mesh`. Collective over the ranks of `halo`.
    ///
    /// # Errors
    /// As [`DiffusionVoidage::compute`].
    pub fn compute_on(
        &mut self,
        particles: &ParticleView,
        mesh: &DiffusionMesh,
        halo: &mut dyn Halo,
        fluid_fraction: &mut [f64],
        particle_fluid_fraction: &mut [f64],
    ) -> Result<VoidageReport> {
        self.run(
            particles,
            &mesh.topology(),
            &mesh.processor(),
            Some(mesh.adjacency()),
            halo,
            fluid_fraction,
            particle_fluid_fraction,
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        particles: &ParticleView,
        topology: &MeshTopology,
        processor: &ProcessorFaces,
        adjacency: Option<&CellFaces>,
        halo: &mut dyn Halo,
        fluid_fraction: &mut [f64],
        particle_fluid_fraction: &mut [f64],
    ) -> Result<VoidageReport> {
        particles.check_lengths()?;
        check_len(
            "particle_fluid_fraction",
            particles.len(),
            particle_fluid_fraction.len(),
        )?;
        let (particle_volume, located) =
            pcm_solid_fraction(particles, topology.cell_volumes, fluid_fraction)?;
        self.size_for(topology.n_cells(), particles.len(), processor.len());
        self.last_tau = 0.0;
        self.last_substeps = 0;

        let threshold = self.size_ratio_threshold;
        let coarse = |i: usize| is_coarse(particles, topology, threshold, i);
        // A non-finite PCM solid fraction (particle volumes that overflow) would turn into NaN in
        // the diffusion: it is signalled to every rank through the d_max reduction (+inf), so that
        // all ranks return the error before any other collective call. A serial run without a
        // coarse particle leaves the check to the bounding (the same error, no diffusion before).
        // One pass finds the largest coarse diameter and lists the coarse particles' cells, the
        // seeds of Gamma's regions (the particle test gathers each host cell's size, so it is
        // made once a call, not again for the seeds).
        self.seed_cells.clear();
        let mut coarse_d_max = 0.0_f64;
        for i in 0..particles.len() {
            if coarse(i) {
                coarse_d_max = coarse_d_max.max(particles.diameter(i));
                self.seed_cells.push(particles.cells[i] as u32);
            }
        }
        let bad_cell = if coarse_d_max == 0.0 && processor.is_empty() {
            None
        } else {
            first_non_finite(fluid_fraction)
        };
        let local_d_max = if bad_cell.is_some() {
            f64::INFINITY
        } else {
            coarse_d_max
        };
        let d_max = halo.reduce_max(local_d_max);
        if !d_max.is_finite() {
            return Err(match bad_cell {
                Some(index) => CouplingError::NonFinite {
                    what: SOLID_FRACTION,
                    index,
                },
                None => match (0..particles.len())
                    .find(|&i| coarse(i) && !particles.diameter(i).is_finite())
                {
                    Some(index) => CouplingError::NonFinite {
                        what: "particle diameter",
                        index,
                    },
                    None => CouplingError::NonFinite {
                        what: "cell solid fraction or particle diameter on another rank",
                        index: 0,
                    },
                },
            });
        }
        if d_max > 0.0 {
            self.gamma_is_pcm = false;
            match self.form {
                DiffusionForm::Paper | DiffusionForm::Conservative => {
                    let tau = self.tau_for(d_max);
                    build_gamma(
                        topology,
                        processor,
                        adjacency,
                        halo,
                        tau,
                        &self.seed_cells,
                        &mut self.reach,
                        &mut self.gamma,
                        (&mut self.halo_local, &mut self.halo_remote),
                        &mut self.buckets,
                        &mut self.gamma_origin,
                    );
                    self.last_substeps = diffuse(
                        topology,
                        processor,
                        adjacency,
                        halo,
                        &self.gamma,
                        Some(self.gamma_origin.version),
                        self.form,
                        tau,
                        self.steps,
                        fluid_fraction,
                        &mut self.scratch,
                    )?;
                    self.last_tau = tau;
                }
                DiffusionForm::PerClass => {
                    self.per_class(
                        particles,
                        topology,
                        processor,
                        adjacency,
                        halo,
                        fluid_fraction,
                    )?;
                }
            }
        } else if !self.gamma_is_pcm {
            self.gamma.fill(GAMMA_PCM);
            self.gamma_is_pcm = true;
            self.gamma_origin.forget();
        }

        bound_and_report(
            particles,
            topology.cell_volumes,
            self.alpha_min,
            (particle_volume, located),
            fluid_fraction,
            particle_fluid_fraction,
        )
    }

    /// Applies the diffusion of the last compute (same Gamma, tau and operator; `perClass` uses
    /// `conservative` with the union region and the largest tau) to a per-volume cell field,
    /// conserving sum_c V_c field_c. A no-op (returning 0) if the last compute skipped the
    /// diffusion. Returns the number of sub-steps. Serial.
    ///
    /// # Errors
    /// As [`smooth_field`]; [`CouplingError::LengthMismatch`] if `topology` is not the mesh of the
    /// last compute; [`CouplingError::NonFinite`] (`field`) if the result overflows (then `field`
    /// holds unspecified values).
    pub fn smooth_cell_field(
        &mut self,
        topology: &MeshTopology,
        field: &mut [f64],
    ) -> Result<usize> {
        topology.validate()?;
        self.smooth_one(
            topology,
            &ProcessorFaces::default(),
            None,
            &mut SerialHalo,
            field,
        )
    }

    /// [`DiffusionVoidage::smooth_cell_field`] on one rank of a decomposed mesh (collective).
    ///
    /// # Errors
    /// As [`DiffusionVoidage::smooth_cell_field`].
    pub fn smooth_cell_field_on(
        &mut self,
        mesh: &DiffusionMesh,
        halo: &mut dyn Halo,
        field: &mut [f64],
    ) -> Result<usize> {
        self.smooth_one(
            &mesh.topology(),
            &mesh.processor(),
            Some(mesh.adjacency()),
            halo,
            field,
        )
    }

    fn smooth_one(
        &mut self,
        topology: &MeshTopology,
        processor: &ProcessorFaces,
        adjacency: Option<&CellFaces>,
        halo: &mut dyn Halo,
        field: &mut [f64],
    ) -> Result<usize> {
        check_len("field", topology.n_cells(), field.len())?;
        check_finite("field", field)?;
        if self.last_tau == 0.0 {
            return Ok(0);
        }
        check_len("gamma", topology.n_cells(), self.gamma.len())?;
        let substeps = diffuse(
            topology,
            processor,
            adjacency,
            halo,
            &self.gamma,
            Some(self.gamma_origin.version),
            self.operator(),
            self.last_tau,
            self.steps,
            field,
            &mut self.scratch,
        )?;
        // A finite field near the top of the f64 range can overflow in the face fluxes.
        check_finite("field", field)?;
        Ok(substeps)
    }

    /// Smooths the implicit exchange fields of [`exchange_fields`](crate::exchange_fields) like
    /// [`DiffusionVoidage::smooth_cell_field`]: Ksl (kg/(m^3 s)) and the momentum density Ksl Us
    /// are diffused, then Us = (Ksl Us) / Ksl (0 where Ksl = 0). Conserves sum_c V_c Ksl_c and
    /// sum_c V_c Ksl_c Us_c, hence the total fluid momentum source for a uniform U; each new Us is
    /// a weighted mean of old ones (the update has non-negative coefficients). Returns the number
    /// of sub-steps per field. Serial.
    ///
    /// A no-op (returning 0, the fields not read) if the last compute skipped the diffusion.
    ///
    /// # Errors
    /// As [`DiffusionVoidage::smooth_cell_field`]; [`CouplingError::InvalidValue`] for Ksl < 0;
    /// [`CouplingError::NonFinite`] (`ksl`, or `ksl us` for the momentum density) if a smoothed
    /// field overflows (then `ksl` and `us` are unchanged).
    pub fn smooth_exchange(
        &mut self,
        topology: &MeshTopology,
        ksl: &mut [f64],
        us: &mut [[f64; 3]],
    ) -> Result<usize> {
        topology.validate()?;
        self.smooth_exchange_impl(
            topology,
            &ProcessorFaces::default(),
            None,
            &mut SerialHalo,
            ksl,
            us,
        )
    }

    /// [`DiffusionVoidage::smooth_exchange`] on one rank of a decomposed mesh (collective).
    ///
    /// # Errors
    /// As [`DiffusionVoidage::smooth_exchange`].
    pub fn smooth_exchange_on(
        &mut self,
        mesh: &DiffusionMesh,
        halo: &mut dyn Halo,
        ksl: &mut [f64],
        us: &mut [[f64; 3]],
    ) -> Result<usize> {
        self.smooth_exchange_impl(
            &mesh.topology(),
            &mesh.processor(),
            Some(mesh.adjacency()),
            halo,
            ksl,
            us,
        )
    }

    fn smooth_exchange_impl(
        &mut self,
        topology: &MeshTopology,
        processor: &ProcessorFaces,
        adjacency: Option<&CellFaces>,
        halo: &mut dyn Halo,
        ksl: &mut [f64],
        us: &mut [[f64; 3]],
    ) -> Result<usize> {
        let n_cells = topology.n_cells();
        check_len("ksl", n_cells, ksl.len())?;
        check_len("us", n_cells, us.len())?;
        // No diffusion in the last compute (no coarse particle): the fields stay as they are,
        // unread, so that the step costs what it does under `centre`.
        if self.last_tau == 0.0 {
            return Ok(0);
        }
        // One pass for the common case (all finite, Ksl >= 0); the checks one by one name the
        // first bad value. It also sees whether Us is non-zero anywhere Ksl is 0.
        let (valid, stray_us) = exchange_inputs_look_valid(ksl, us);
        if !valid {
            check_finite("ksl", ksl)?;
            check_finite3("us", us)?;
            if let Some(index) = ksl.iter().position(|&k| k < 0.0) {
                return Err(CouplingError::InvalidValue {
                    what: "ksl",
                    index,
                    value: ksl[index],
                    valid: "[0, inf) kg/(m3 s)",
                });
            }
        }
        check_len("gamma", n_cells, self.gamma.len())?;
        self.size_for(n_cells, self.class_of.len(), processor.len());
        let op = self.operator();
        let (tau, steps) = (self.last_tau, self.steps);
        // One plan for the four fields: Ksl (>= 0) is non-zero wherever a momentum component
        // is, so its reach covers theirs; one pass over the faces per sub-step for all four.
        let plan = plan_diffusion(
            topology,
            processor,
            adjacency,
            halo,
            &self.gamma,
            Some(self.gamma_origin.version),
            op,
            tau,
            steps,
            ksl,
            &mut self.scratch,
        )?;
        // Composed (few seeds): only the seeds are packed, into an `exchange` that is zero
        // elsewhere, and only the cells their responses cover are checked and unpacked.
        let composed = plan.composed();
        if composed {
            if !self.exchange_is_zero {
                self.exchange.fill([0.0; 4]);
                self.exchange_is_zero = true;
            }
            for &s in self.scratch.seeds() {
                let s = s as usize;
                self.exchange[s] = pack_exchange(ksl[s], us[s]);
            }
        } else {
            for ((e, &k), &u) in self.exchange.iter_mut().zip(ksl.iter()).zip(us.iter()) {
                *e = pack_exchange(k, u);
            }
            self.exchange_is_zero = false;
        }
        let substeps = run_diffusion(
            processor,
            adjacency,
            halo,
            &self.gamma,
            plan,
            &mut self.exchange,
            &mut self.scratch,
        );
        if composed {
            self.unpack_composed(stray_us, ksl, us)?;
            return Ok(substeps);
        }
        // Finite fields near the top of the f64 range can overflow in the face fluxes. Checked
        // after the last collective call, so that the other ranks are not left waiting.
        if let Some(index) = first_non_finite(self.exchange.as_flattened()) {
            return Err(exchange_overflow(&self.exchange, index / 4));
        }
        for ((u, k), e) in us.iter_mut().zip(ksl.iter_mut()).zip(&self.exchange) {
            (*k, *u) = unpack_exchange(e);
        }
        Ok(substeps)
    }

    /// The end of [`DiffusionVoidage::smooth_exchange_impl`] for a plan composed from unit
    /// responses: the cells the responses cover are checked and unpacked, and `exchange` is left
    /// zero. Every other cell has Ksl = 0 before and after, and Us = 0 after (set only where
    /// `stray_us` says one is not).
    fn unpack_composed(
        &mut self,
        stray_us: bool,
        ksl: &mut [f64],
        us: &mut [[f64; 3]],
    ) -> Result<()> {
        let exchange = &mut self.exchange;
        // Sums of finite seed values times weights cannot overflow below the bound (with a
        // margin for rounding): the covered cells are checked only above it.
        if self.scratch.composed_bound() >= 0.25 * f64::MAX {
            if let Some(c) = self
                .scratch
                .covered()
                .find(|&c| !exchange[c].iter().all(|x| x.is_finite()))
            {
                let error = exchange_overflow(exchange, c);
                self.exchange_is_zero = false;
                return Err(error);
            }
        }
        if stray_us {
            for (u, &k) in us.iter_mut().zip(ksl.iter()) {
                if k == 0.0 {
                    *u = [0.0; 3];
                }
            }
        }
        // The seeds' values are in the responses now; every covered cell with a non-zero entry
        // gets its new values, once (the entry is zeroed as it is read, so a cell that two
        // responses cover is not read again), and the others keep Ksl = 0, Us = 0.
        for &s in self.scratch.seeds() {
            (ksl[s as usize], us[s as usize]) = (0.0, [0.0; 3]);
        }
        for c in self.scratch.covered() {
            let e = std::mem::replace(&mut exchange[c], [0.0; 4]);
            if e != [0.0; 4] {
                (ksl[c], us[c]) = unpack_exchange(&e);
            }
        }
        Ok(())
    }

    /// With `true`, the diffusions are swept sub-step by sub-step even where few non-zero cells
    /// would let them be composed from unit responses (`responses.rs`; the results differ by
    /// round-off): for comparisons and benchmarks.
    pub fn set_sweep_only(&mut self, sweep_only: bool) {
        self.scratch.set_sweep_only(sweep_only);
    }

    /// tau = b^2 / 4 with b = bandwidth * d, m^2.
    fn tau_for(&self, diameter: f64) -> f64 {
        let b = self.bandwidth * diameter;
        0.25 * b * b
    }

    /// Operator used outside the per-class voidage.
    fn operator(&self) -> DiffusionForm {
        match self.form {
            DiffusionForm::Paper => DiffusionForm::Paper,
            DiffusionForm::Conservative | DiffusionForm::PerClass => DiffusionForm::Conservative,
        }
    }

    /// Sizes the scratch (allocates only when the mesh or particle count changes).
    fn size_for(&mut self, n_cells: usize, n_particles: usize, n_processor: usize) {
        if self.gamma.len() != n_cells {
            self.gamma.resize(n_cells, GAMMA_PCM);
            self.gamma_is_pcm = false;
            self.gamma_origin.forget();
            self.reach.resize(n_cells, -1);
            self.class_field.resize(n_cells, 0.0);
            self.exchange.resize(n_cells, [0.0; 4]);
            self.exchange_is_zero = false;
        }
        if self.class_of.len() != n_particles {
            self.class_of.resize(n_particles, usize::MAX);
            self.seed_cells.reserve(n_particles);
            if self.form == DiffusionForm::PerClass {
                // perClass lists every diameter before merging them into classes.
                self.class_seed_cells.reserve(n_particles);
                self.classes.reserve(n_particles);
                self.class_flags.reserve(n_particles);
            }
        }
        if self.halo_local.len() != n_processor {
            self.halo_local.resize(n_processor, 0.0);
            self.halo_remote.resize(n_processor, 0.0);
        }
    }

    /// `perClass`: PCM for the fine classes plus one conservative diffusion per coarse class.
    /// `total` holds the PCM solid fraction of all particles on entry and the result on exit.
    ///
    /// The classes are found over all slots with a radius (the same list on every rank) from the
    /// sorted diameters, so they do not depend on the particle order: a class is a run of
    /// diameters within `CLASS_TOLERANCE` (relative) of its smallest one, and is coarse if any of
    /// its particles is coarse on any rank. Classes are in increasing diameter on every rank.
    fn per_class(
        &mut self,
        particles: &ParticleView,
        topology: &MeshTopology,
        processor: &ProcessorFaces,
        adjacency: Option<&CellFaces>,
        halo: &mut dyn Halo,
        total: &mut [f64],
    ) -> Result<()> {
        let threshold = self.size_ratio_threshold;
        let coarse = |i: usize| is_coarse(particles, topology, threshold, i);
        let n_cells = topology.n_cells();

        // Classes from the sorted diameters, so that they do not depend on the particle order:
        // each class starts at the smallest diameter not yet classed and takes every larger one
        // within CLASS_TOLERANCE of it.
        self.classes.clear();
        for i in 0..particles.len() {
            if particles.radii[i] > 0.0 {
                self.classes.push(SizeClass {
                    diameter: particles.diameter(i),
                    coarse: false,
                });
            }
        }
        self.classes
            .sort_unstable_by(|a, b| a.diameter.total_cmp(&b.diameter));
        // `dedup_by` passes (later, kept): a later diameter joins the class of the last kept one.
        self.classes
            .dedup_by(|d, first| d.diameter - first.diameter <= CLASS_TOLERANCE * first.diameter);
        for i in 0..particles.len() {
            self.class_of[i] = usize::MAX;
            if particles.radii[i] <= 0.0 {
                continue;
            }
            let d = particles.diameter(i);
            // The class whose first (smallest) diameter is the largest one <= d.
            let k = self.classes.partition_point(|c| c.diameter <= d) - 1;
            self.class_of[i] = k;
            if coarse(i) {
                self.classes[k].coarse = true;
            }
        }
        self.class_flags.clear();
        self.class_flags
            .extend(self.classes.iter().map(|c| f64::from(u8::from(c.coarse))));
        halo.reduce_max_in_place(&mut self.class_flags);
        for (c, &f) in self.classes.iter_mut().zip(&self.class_flags) {
            c.coarse = f > 0.0;
        }

        // Fine classes: PCM.
        total.fill(0.0);
        for i in 0..particles.len() {
            let k = self.class_of[i];
            if k != usize::MAX && !self.classes[k].coarse && particles.cells[i] >= 0 {
                total[particles.cells[i] as usize] += particles.volume(i);
            }
        }
        for (t, v) in total.iter_mut().zip(topology.cell_volumes) {
            *t /= v;
        }

        // Coarse classes: each diffused on its own.
        let mut tau_max = 0.0_f64;
        for k in 0..self.classes.len() {
            if !self.classes[k].coarse {
                continue;
            }
            let tau = self.tau_for(self.classes[k].diameter);
            tau_max = tau_max.max(tau);
            self.class_field.fill(0.0);
            for i in 0..particles.len() {
                if self.class_of[i] == k && particles.cells[i] >= 0 {
                    self.class_field[particles.cells[i] as usize] += particles.volume(i);
                }
            }
            for (x, v) in self.class_field.iter_mut().zip(topology.cell_volumes) {
                *x /= v;
            }
            self.class_seed_cells.clear();
            for i in 0..particles.len() {
                if self.class_of[i] == k && coarse(i) {
                    self.class_seed_cells.push(particles.cells[i] as u32);
                }
            }
            build_gamma(
                topology,
                processor,
                adjacency,
                halo,
                tau,
                &self.class_seed_cells,
                &mut self.reach,
                &mut self.gamma,
                (&mut self.halo_local, &mut self.halo_remote),
                &mut self.buckets,
                &mut self.gamma_origin,
            );
            self.last_substeps += diffuse(
                topology,
                processor,
                adjacency,
                halo,
                &self.gamma,
                Some(self.gamma_origin.version),
                DiffusionForm::Conservative,
                tau,
                self.steps,
                &mut self.class_field,
                &mut self.scratch,
            )?;
            for (t, x) in total.iter_mut().zip(&self.class_field).take(n_cells) {
                *t += x;
            }
        }
        // Gamma for smoothing other fields: union of the coarse regions (the seeds `run`
        // listed), largest tau.
        build_gamma(
            topology,
            processor,
            adjacency,
            halo,
            tau_max,
            &self.seed_cells,
            &mut self.reach,
            &mut self.gamma,
            (&mut self.halo_local, &mut self.halo_remote),
            &mut self.buckets,
            &mut self.gamma_origin,
        );
        self.last_tau = tau_max;
        Ok(())
    }
}

/// One pass over the exchange fields: (every Ksl finite and >= 0 and every Us finite, some Us
/// non-zero where Ksl = 0). On the bits, without branches, so that it vectorises: the common
/// case (valid) costs one read of the fields.
fn exchange_inputs_look_valid(ksl: &[f64], us: &[[f64; 3]]) -> (bool, bool) {
    // NaN fails every comparison, so each test below is false for it.
    let in_range = |lo: f64, x: f64| (x >= lo) & (x <= f64::MAX);
    let ksl_valid = ksl.iter().fold(true, |v, &k| v & in_range(0.0, k));
    let us_valid = us
        .as_flattened()
        .iter()
        .fold(true, |v, &x| v & in_range(-f64::MAX, x));
    let stray = ksl.iter().zip(us).fold(false, |s, (&k, u)| {
        s | ((k == 0.0) & ((u[0] != 0.0) | (u[1] != 0.0) | (u[2] != 0.0)))
    });
    (ksl_valid & us_valid, stray)
}

/// Ksl and the momentum density Ksl Us of one cell, diffused together.
fn pack_exchange(k: f64, u: [f64; 3]) -> [f64; 4] {
    [k, k * u[0], k * u[1], k * u[2]]
}

/// Ksl and Us of one cell from its diffused Ksl and momentum density Ksl Us. No division where
/// Ksl = 0: OpenFOAM traps the NaN of 0 / 0 (FOAM_SIGFPE).
fn unpack_exchange(e: &[f64; 4]) -> (f64, [f64; 3]) {
    let u = if e[0] > 0.0 {
        let v = [e[1] / e[0], e[2] / e[0], e[3] / e[0]];
        if v.iter().all(|c| c.is_finite()) {
            v
        } else {
            [0.0; 3]
        }
    } else {
        [0.0; 3]
    };
    (e[0], u)
}

/// The error of a diffused exchange entry that overflowed, in `cell`.
fn exchange_overflow(exchange: &[[f64; 4]], cell: usize) -> CouplingError {
    let what = if exchange[cell][0].is_finite() {
        "ksl us"
    } else {
        "ksl"
    };
    CouplingError::NonFinite { what, index: cell }
}

/// The seeds (host cells, face layers of the regions) that the Gamma held was made from, and a
/// version counted up at every change of Gamma's values, by which the diffusion plans know their
/// conductances are still those of this Gamma.
#[derive(Debug, Clone, Default)]
struct GammaOrigin {
    /// Mesh of the seeds (`None`: not comparable, rebuild).
    mesh: Option<u64>,
    /// The seeds' host cells, in particle order.
    cells: Vec<u32>,
    /// Each seed's face layers, counted for `sigma`.
    layers: Vec<i32>,
    /// Bits of the kernel's standard deviation `layers` were counted for, m.
    sigma: u64,
    /// The layers of the call being made, when only sigma changed.
    next_layers: Vec<i32>,
    version: u64,
    /// Times the regions were made again (whether or not Gamma's values changed).
    rebuilds: u64,
    /// Scratch of the grid's cover test.
    cover: CoverScratch,
    /// Rebuilds the cover test settled (Gamma diffusive everywhere, no spreading).
    covers_shown: u64,
}

impl GammaOrigin {
    /// Gamma was written otherwise.
    fn forget(&mut self) {
        self.mesh = None;
        self.version += 1;
    }
}

/// `true` if particle `i` is on this rank and d / h_host >= threshold.
fn is_coarse(particles: &ParticleView, topology: &MeshTopology, threshold: f64, i: usize) -> bool {
    match usize::try_from(particles.cells[i]) {
        Ok(c) => particles.diameter(i) >= threshold * topology.cell_size[c],
        Err(_) => false,
    }
}

/// Gamma = 1 within the layers of the regions of the seeds in `seed_cells` (the host cells of
/// the selected particles, in particle order), 0.001 elsewhere.
///
/// `reach[c]` = max over selected particles p of (layers_p - graph distance from host_p to c)
/// (-1: outside every region): the fixpoint of relaxing reach[n] >= reach[p] - 1 over the faces,
/// found by alternating forward and backward face sweeps (two suffice on a structured mesh, as for
/// a chamfer distance transform) and, in parallel, across the processor faces until no rank
/// changes. The fixpoint is unique, so it does not depend on the decomposition. Collective.
#[allow(clippy::too_many_arguments)]
fn build_gamma(
    topology: &MeshTopology,
    processor: &ProcessorFaces,
    adjacency: Option<&CellFaces>,
    halo: &mut dyn Halo,
    tau: f64,
    seed_cells: &[u32],
    reach: &mut [i32],
    gamma: &mut [f64],
    (local, remote): (&mut Vec<f64>, &mut Vec<f64>),
    buckets: &mut Vec<Vec<u32>>,
    origin: &mut GammaOrigin,
) {
    let sigma = (2.0 * tau).sqrt();
    // Gamma follows from the seeds (cells and layers) alone: on an owned mesh, the seeds of
    // the Gamma held keep it (the common step: every coarse particle stayed in its cell). On a
    // decomposed mesh the regions continue across the processor faces, so a rank's Gamma
    // follows from every rank's seeds: it is kept only when no rank's seeds changed, which one
    // reduction tells every rank alike (collective).
    let mesh = adjacency.map(CellFaces::id);
    let same_mesh = mesh.is_some() && origin.mesh == mesh;
    // A seed's layers follow from its cell and sigma on the mesh: with the sigma of the seeds
    // held, the same cells in the same order are the same seeds, without a division each.
    let same_cells = same_mesh && origin.cells == seed_cells;
    let unchanged = same_cells
        && (origin.sigma == sigma.to_bits() || {
            region_layers(topology, sigma, seed_cells, &mut origin.next_layers);
            origin.next_layers == origin.layers
        });
    let keep = if processor.is_empty() {
        unchanged
    } else {
        halo.reduce_max(f64::from(u8::from(!unchanged))) == 0.0
    };
    if keep {
        // Kept, the seeds held are also those of this sigma.
        origin.sigma = sigma.to_bits();
        return;
    }
    origin.cells.clear();
    origin.cells.extend_from_slice(seed_cells);
    region_layers(topology, sigma, seed_cells, &mut origin.layers);
    origin.sigma = sigma.to_bits();
    origin.mesh = mesh;
    origin.rebuilds += 1;
    // A grid whose every block holds a seed is covered (a dense scene): Gamma is diffusive
    // everywhere, and only the sign of the reach would have been used. Decomposed, every rank's
    // grid must be covered by its own seeds (a path inside a rank is one of the mesh's, so its
    // cells are then covered whatever the other ranks hold): one reduction tells every rank
    // alike, and all of them skip the spreading, whose exchanges are collective, or none.
    let covered_here = adjacency
        .and_then(CellFaces::grid)
        .is_some_and(|grid| grid.seeds_cover(&origin.cells, &origin.layers, &mut origin.cover));
    let covered = if processor.is_empty() {
        covered_here
    } else {
        halo.reduce_max(f64::from(u8::from(!covered_here))) == 0.0
    };
    if covered {
        origin.covers_shown += 1;
        set_gamma(gamma, |_| GAMMA_DIFFUSE, origin);
        return;
    }
    reach.fill(-1);
    let mut top = -1;
    for b in buckets.iter_mut() {
        b.clear();
    }
    let seed = |c: usize, value: i32, reach: &mut [i32], buckets: &mut Vec<Vec<u32>>| {
        if value > reach[c] {
            reach[c] = value;
            if adjacency.is_some() && value >= 1 {
                let v = value as usize;
                if buckets.len() <= v {
                    buckets.resize_with(v + 1, Vec::new);
                }
                buckets[v].push(c as u32);
            }
        }
    };
    for (&c, &layers) in origin.cells.iter().zip(&origin.layers) {
        seed(c as usize, layers, reach, buckets);
        top = top.max(layers);
    }
    loop {
        if top >= 1 {
            match adjacency {
                Some(adj) => spread(adj, reach, buckets, processor.is_empty()),
                None => relax(topology, reach),
            }
        }
        for (l, &c) in local.iter_mut().zip(processor.cells) {
            *l = f64::from(reach[c as usize]);
        }
        halo.exchange(local, remote);
        let mut changed = false;
        for (&c, &r) in processor.cells.iter().zip(remote.iter()) {
            let from_remote = r as i32 - 1;
            let c = c as usize;
            if from_remote > reach[c] {
                seed(c, from_remote, reach, buckets);
                top = top.max(from_remote);
                changed = true;
            }
        }
        if halo.reduce_max(f64::from(u8::from(changed))) == 0.0 {
            break;
        }
    }
    set_gamma(
        gamma,
        |c| {
            if reach[c] >= 0 {
                GAMMA_DIFFUSE
            } else {
                GAMMA_PCM
            }
        },
        origin,
    );
}

/// Writes `value(c)` into `gamma[c]`, counting up the version only if a value changed: seeds that
/// moved often leave the same Gamma (a dense bed covers its cells either way), and then the
/// plans keep their conductances without comparing Gamma cell by cell again.
fn set_gamma(gamma: &mut [f64], value: impl Fn(usize) -> f64, origin: &mut GammaOrigin) {
    let mut changed = false;
    for (c, g) in gamma.iter_mut().enumerate() {
        let v = value(c);
        changed |= g.to_bits() != v.to_bits();
        *g = v;
    }
    if changed {
        origin.version += 1;
    }
}

/// Each seed's face layers, ceil(sqrt 3 REGION_SIGMAS sigma / h_c) for its cell c (at most
/// MAX_LAYERS), into `layers`. Consecutive seeds in cells of one size (every cell of a box
/// mesh) share one division.
fn region_layers(topology: &MeshTopology, sigma: f64, cells: &[u32], layers: &mut Vec<i32>) {
    layers.clear();
    let mut last: Option<(u64, i32)> = None;
    for &c in cells {
        let h = topology.cell_size[c as usize];
        let l = match last {
            Some((bits, l)) if bits == h.to_bits() => l,
            _ => {
                let l = (3.0_f64.sqrt() * REGION_SIGMAS * sigma / h)
                    .ceil()
                    .min(MAX_LAYERS) as i32;
                last = Some((h.to_bits(), l));
                l
            }
        };
        layers.push(l);
    }
}

/// The same fixpoint as [`relax`], highest reach first over the cells' neighbours. `buckets[v]`
/// holds the cells raised to v (stale entries are skipped); emptied on return.
///
/// Regions that cover much of the mesh (dense coarse particles) are spread by one pass over the
/// cells per level, in cell order, so that the neighbour rows are read in memory order; sparse
/// regions by the bucket queue, whose cost follows the regions instead of the mesh but visits
/// the cells in random order (about 4x the cost per cell). Both give the same reach.
///
/// With `stop_when_covered` the spreading ends once every cell has a reach >= 0: only the sign
/// is used for Gamma, and the values themselves are needed only to continue a region across
/// processor faces (so decomposed meshes pass `false`).
fn spread(
    adjacency: &CellFaces,
    reach: &mut [i32],
    buckets: &mut [Vec<u32>],
    stop_when_covered: bool,
) {
    let top = buckets.len().saturating_sub(1);
    let n_cells = reach.len();
    fn raise(other: usize, value: i32, reach: &mut [i32], uncovered: &mut usize) {
        if reach[other] < 0 {
            *uncovered = uncovered.saturating_sub(1);
        }
        reach[other] = value;
    }
    // Cells the regions may cover: an octahedron of (4/3) v^3 cells per seed of reach v.
    let region_estimate = buckets
        .iter()
        .enumerate()
        .map(|(v, b)| b.len() as f64 * (4.0 / 3.0) * (v as f64).powi(3))
        .sum::<f64>()
        .min(n_cells as f64);
    // On a grid, regions that may cover a quarter of the mesh take the six passes of the
    // grid's transform: on the dense scene moving 0.05 h a step, where every step moves some
    // seeds, the spreading took about 0.55 ms a call here and takes about 0.05 ms so.
    if let Some(grid) = adjacency.grid() {
        if n_cells as f64 <= 4.0 * region_estimate {
            grid.spread_reach(reach);
            for b in buckets.iter_mut() {
                b.clear();
            }
            return;
        }
    }
    let mut uncovered = if stop_when_covered {
        reach.iter().filter(|&&r| r < 0).count()
    } else {
        usize::MAX
    };
    if (top * n_cells) as f64 <= 16.0 * region_estimate {
        for v in (1..=top).rev() {
            if uncovered == 0 {
                break;
            }
            let v = v as i32;
            // Blocks without a cell at level v are skipped after one branch-free compare of
            // their entries (the cells raised below get v - 1, so the blocks' test stays exact).
            const BLOCK: usize = 16;
            for start in (0..n_cells).step_by(BLOCK) {
                let end = (start + BLOCK).min(n_cells);
                if !reach[start..end]
                    .iter()
                    .fold(false, |any, &r| any | (r == v))
                {
                    continue;
                }
                for c in start..end {
                    if reach[c] == v {
                        for &other in adjacency.neighbours_of(c) {
                            let other = other as usize;
                            if reach[other] < v - 1 {
                                raise(other, v - 1, reach, &mut uncovered);
                            }
                        }
                    }
                }
            }
        }
        for b in buckets.iter_mut() {
            b.clear();
        }
        return;
    }
    for v in (1..buckets.len()).rev() {
        if uncovered == 0 {
            buckets[v].clear();
            continue;
        }
        let mut k = 0;
        while k < buckets[v].len() {
            let c = buckets[v][k] as usize;
            k += 1;
            if reach[c] != v as i32 {
                continue;
            }
            for &other in adjacency.neighbours_of(c) {
                let other = other as usize;
                if reach[other] < v as i32 - 1 {
                    raise(other, v as i32 - 1, reach, &mut uncovered);
                    if v >= 2 {
                        buckets[v - 1].push(other as u32);
                    }
                }
            }
        }
        buckets[v].clear();
    }
}

/// Relaxes reach[n] >= reach[p] - 1 (both ways) over the internal faces until nothing changes.
fn relax(topology: &MeshTopology, reach: &mut [i32]) {
    let update = |f: usize, reach: &mut [i32]| {
        let (p, n) = (topology.owner[f] as usize, topology.neighbour[f] as usize);
        if reach[p] - 1 > reach[n] {
            reach[n] = reach[p] - 1;
            true
        } else if reach[n] - 1 > reach[p] {
            reach[p] = reach[n] - 1;
            true
        } else {
            false
        }
    };
    loop {
        let mut changed = false;
        for f in 0..topology.n_faces() {
            changed |= update(f, reach);
        }
        for f in (0..topology.n_faces()).rev() {
            changed |= update(f, reach);
        }
        if !changed {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::MeshView;
    use crate::test_util::BoxMesh;
    use crate::test_util::SplitMix64;
    use crate::voidage::CentreVoidage;

    const FORMS: [DiffusionForm; 3] = [
        DiffusionForm::Paper,
        DiffusionForm::Conservative,
        DiffusionForm::PerClass,
    ];

    struct Cloud {
        pos: Vec<[f64; 3]>,
        radii: Vec<f64>,
        cells: Vec<i32>,
    }

    impl Cloud {
        fn new() -> Self {
            Self {
                pos: Vec::new(),
                radii: Vec::new(),
                cells: Vec::new(),
            }
        }
        fn push(&mut self, m: &BoxMesh, ijk: [usize; 3], d: f64) {
            let c = m.cell(ijk[0], ijk[1], ijk[2]);
            self.pos.push(m.centres[c]);
            self.radii.push(0.5 * d);
            self.cells.push(c as i32);
        }
        fn view(&self) -> ParticleView<'_> {
            ParticleView::new(&self.pos, &self.pos, &self.radii, &self.cells).unwrap()
        }
    }

    fn random_cell(rng: &mut SplitMix64, dims: [usize; 3]) -> [usize; 3] {
        dims.map(|n| rng.below(n as u64) as usize)
    }

    fn run(
        model: &mut DiffusionVoidage,
        m: &BoxMesh,
        cloud: &Cloud,
    ) -> (Vec<f64>, Vec<f64>, VoidageReport) {
        let mut alpha = vec![0.0; m.volumes.len()];
        let mut pa = vec![0.0; cloud.pos.len()];
        let rep = model
            .compute(&cloud.view(), &m.topology(), &mut alpha, &mut pa)
            .unwrap();
        (alpha, pa, rep)
    }

    /// Particles of diameter `d` in `cells`, through the model on the owned mesh `mesh` of `m`:
    /// (the particles, alpha_f, the particles' alpha_f).
    fn on_owned_mesh(
        model: &mut DiffusionVoidage,
        m: &BoxMesh,
        mesh: &crate::voidage::DiffusionMesh,
        cells: &[[usize; 3]],
        d: f64,
    ) -> (Cloud, Vec<f64>, Vec<f64>) {
        let mut cloud = Cloud::new();
        for &ijk in cells {
            cloud.push(m, ijk, d);
        }
        let mut alpha = vec![0.0; m.volumes.len()];
        let mut pa = vec![0.0; cells.len()];
        model
            .compute_on(&cloud.view(), mesh, &mut SerialHalo, &mut alpha, &mut pa)
            .unwrap();
        (cloud, alpha, pa)
    }

    fn conserved(alpha: &[f64], volumes: &[f64], rep: &VoidageReport) -> f64 {
        let in_cells: f64 = alpha.iter().zip(volumes).map(|(a, v)| (1.0 - a) * v).sum();
        (in_cells + rep.clipped_volume - rep.particle_volume).abs() / rep.particle_volume
    }

    #[test]
    fn validates_settings() {
        let f = DiffusionForm::Paper;
        assert!(DiffusionVoidage::new(0.3, 2.0, 0.2, 1, f).is_ok());
        for (args, key) in [
            ((0.0, 2.0, 0.2, 1), "alphaMin"),
            ((0.3, 0.0, 0.2, 1), "bandwidth"),
            ((0.3, 2.0, -1.0, 1), "sizeRatioThreshold"),
            ((0.3, 2.0, 0.2, 0), "diffusionSteps"),
        ] {
            match DiffusionVoidage::new(args.0, args.1, args.2, args.3, f) {
                Err(CouplingError::OutOfRange { key: k, .. }) => assert_eq!(k, key),
                other => panic!("expected OutOfRange for {key}, got {other:?}"),
            }
        }
    }

    #[test]
    fn fine_particles_only_give_exactly_pcm() {
        let m = BoxMesh::new(6, 6, 6, 0.01);
        let mut rng = SplitMix64::new(3);
        let mut cloud = Cloud::new();
        for _ in 0..300 {
            let ijk = [
                rng.below(6) as usize,
                rng.below(6) as usize,
                rng.below(6) as usize,
            ];
            cloud.push(&m, ijk, rng.range(0.5e-3, 1.99e-3)); // d / h < 0.2
        }
        let mesh = MeshView::new(&m.centres, &m.volumes).unwrap();
        let mut alpha_pcm = vec![0.0; m.volumes.len()];
        let mut pa_pcm = vec![0.0; cloud.pos.len()];
        let rep_pcm = CentreVoidage::new(0.3)
            .unwrap()
            .compute(&cloud.view(), &mesh, &mut alpha_pcm, &mut pa_pcm)
            .unwrap();
        for form in FORMS {
            let mut model = DiffusionVoidage::new(0.3, 2.0, 0.2, 1, form).unwrap();
            let (alpha, pa, rep) = run(&mut model, &m, &cloud);
            assert_eq!(alpha, alpha_pcm, "{form:?}");
            assert_eq!(pa, pa_pcm);
            assert_eq!(rep, rep_pcm);
            assert_eq!(model.last_tau(), 0.0);
            assert_eq!(model.last_substeps(), 0);
        }
    }

    /// A coarse particle alone: support after n sub-steps is n layers, inside the Gamma = 1
    /// region, so the discrete variance is exactly 2 tau per direction, tau = (bandwidth d)^2 / 4.
    #[test]
    fn single_coarse_particle_spreads_with_kernel_variance() {
        let m = BoxMesh::new(21, 21, 21, 0.01);
        let mut cloud = Cloud::new();
        cloud.push(&m, [10, 10, 10], 0.01); // d / h = 1
        for form in FORMS {
            let mut model = DiffusionVoidage::new(0.3, 2.0, 0.2, 1, form).unwrap();
            let (alpha, _, rep) = run(&mut model, &m, &cloud);
            let tau = 0.25 * (2.0 * 0.01_f64).powi(2);
            assert!((model.last_tau() - tau).abs() < 1e-18);
            // dtau_max = 0.9 h^2 / 6 = 1.5e-5 -> 7 sub-steps.
            assert_eq!(model.last_substeps(), 7);
            let x0 = m.centres[m.cell(10, 10, 10)][0];
            let (mut mass, mut second) = (0.0, 0.0);
            for (c, a) in alpha.iter().enumerate() {
                let s = (1.0 - a) * m.volumes[c];
                mass += s;
                second += s * (m.centres[c][0] - x0).powi(2);
            }
            let var = second / mass;
            assert!(
                (var / (2.0 * tau) - 1.0).abs() < 1e-9,
                "{form:?}: variance {var}"
            );
            assert!(conserved(&alpha, &m.volumes, &rep) < 1e-12);
            // PCM would give pi / 6 = 0.52 in the host cell.
            assert!(
                rep.max_solid_fraction < 0.2 * std::f64::consts::FRAC_PI_6,
                "spread out"
            );
            assert_eq!(rep.clipped_cells, 0);
        }
    }

    #[test]
    fn conserves_volume_and_bounds_with_clipping() {
        let m = BoxMesh::new(10, 10, 10, 0.01);
        let mut rng = SplitMix64::new(11);
        let mut cloud = Cloud::new();
        for _ in 0..60 {
            let ijk = [
                4 + rng.below(3) as usize,
                4 + rng.below(3) as usize,
                4 + rng.below(3) as usize,
            ];
            cloud.push(&m, ijk, 0.012);
        }
        for _ in 0..500 {
            let ijk = [
                rng.below(10) as usize,
                rng.below(10) as usize,
                rng.below(10) as usize,
            ];
            cloud.push(&m, ijk, 0.001);
        }
        cloud.cells[0] = -1; // one particle off this rank
        for form in FORMS {
            let mut model = DiffusionVoidage::new(0.6, 1.0, 0.2, 3, form).unwrap();
            let (alpha, pa, rep) = run(&mut model, &m, &cloud);
            assert!(rep.clipped_cells > 0, "{form:?} should clip");
            assert!(rep.clipped_volume > 0.0);
            let rel = conserved(&alpha, &m.volumes, &rep);
            assert!(rel < 1e-12, "{form:?}: relative volume error {rel}");
            assert!(alpha.iter().all(|&a| (0.6..=1.0).contains(&a)));
            assert_eq!(rep.located, cloud.pos.len() - 1);
            assert_eq!(pa[0], 1.0);
            for (i, &c) in cloud.cells.iter().enumerate().skip(1) {
                assert_eq!(pa[i], alpha[c as usize]);
            }
        }
    }

    /// `perClass` = PCM of the fine class + `conservative` diffusion of the coarse class alone.
    #[test]
    fn per_class_is_sum_of_fine_pcm_and_coarse_diffusion() {
        let m = BoxMesh::new(12, 12, 12, 0.01);
        let mut rng = SplitMix64::new(5);
        let (mut all, mut coarse, mut fine) = (Cloud::new(), Cloud::new(), Cloud::new());
        for n in 0..400 {
            let ijk = [
                rng.below(12) as usize,
                rng.below(12) as usize,
                rng.below(12) as usize,
            ];
            let big = n % 20 == 0;
            let d = if big { 0.012 } else { 0.001 };
            all.push(&m, ijk, d);
            if big {
                coarse.push(&m, ijk, d);
            } else {
                fine.push(&m, ijk, d);
            }
        }
        let alpha_min = 0.05;
        let mut per_class =
            DiffusionVoidage::new(alpha_min, 1.5, 0.2, 2, DiffusionForm::PerClass).unwrap();
        let (alpha, _, rep) = run(&mut per_class, &m, &all);
        assert_eq!(rep.clipped_cells, 0);
        let mut cons =
            DiffusionVoidage::new(alpha_min, 1.5, 0.2, 2, DiffusionForm::Conservative).unwrap();
        let (alpha_coarse, _, _) = run(&mut cons, &m, &coarse);
        let mesh = MeshView::new(&m.centres, &m.volumes).unwrap();
        let mut alpha_fine = vec![0.0; m.volumes.len()];
        let mut pa = vec![0.0; fine.pos.len()];
        CentreVoidage::new(alpha_min)
            .unwrap()
            .compute(&fine.view(), &mesh, &mut alpha_fine, &mut pa)
            .unwrap();
        for c in 0..alpha.len() {
            let expect = (1.0 - alpha_coarse[c]) + (1.0 - alpha_fine[c]);
            assert!(((1.0 - alpha[c]) - expect).abs() < 1e-14, "cell {c}");
        }
        // The single-field form also smooths the fines inside the coarse regions.
        let (alpha_single, _, _) = run(&mut cons, &m, &all);
        let diff = alpha
            .iter()
            .zip(&alpha_single)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff > 1e-6);
        assert!(conserved(&alpha, &m.volumes, &rep) < 1e-12);
    }

    #[test]
    fn per_class_uses_each_class_bandwidth() {
        let m = BoxMesh::new(15, 15, 15, 0.01);
        let mut cloud = Cloud::new();
        cloud.push(&m, [4, 7, 7], 0.01);
        cloud.push(&m, [10, 7, 7], 0.02);
        let mut model = DiffusionVoidage::new(0.3, 1.0, 0.2, 1, DiffusionForm::PerClass).unwrap();
        let (alpha, _, rep) = run(&mut model, &m, &cloud);
        assert!((model.last_tau() - 0.25 * 0.02 * 0.02).abs() < 1e-18);
        // Class 1: tau = 2.5e-5 -> 2 sub-steps; class 2: tau = 1e-4 -> 7 sub-steps.
        assert_eq!(model.last_substeps(), 2 + 7);
        assert!(conserved(&alpha, &m.volumes, &rep) < 1e-12);
    }

    /// The owned-mesh path (sub-steps near the particles only, bucket-queue regions) gives the
    /// whole-mesh path's field bit for bit, dilute (local) and dense (whole mesh) alike.
    #[test]
    fn local_sweeps_equal_whole_mesh_sweeps() {
        use crate::voidage::{DiffusionMesh, ProcessorFaces, SerialHalo};
        let m = BoxMesh::new(24, 20, 18, 0.01);
        let mesh = DiffusionMesh::new(&m.topology(), &ProcessorFaces::default()).unwrap();
        let mut rng = SplitMix64::new(17);
        for (n_coarse, n_fine) in [(1, 0), (3, 40), (200, 2000)] {
            let mut cloud = Cloud::new();
            for _ in 0..n_coarse {
                let ijk = [
                    rng.below(24) as usize,
                    rng.below(20) as usize,
                    rng.below(18) as usize,
                ];
                cloud.push(&m, ijk, rng.range(0.01, 0.025));
            }
            for _ in 0..n_fine {
                let ijk = [
                    rng.below(24) as usize,
                    rng.below(20) as usize,
                    rng.below(18) as usize,
                ];
                cloud.push(&m, ijk, 0.001);
            }
            for form in FORMS {
                let mut a = DiffusionVoidage::new(0.05, 1.5, 0.2, 2, form).unwrap();
                let mut b = a.clone();
                b.set_sweep_only(true);
                let (alpha, pa, rep) = run(&mut a, &m, &cloud);
                let mut alpha2 = vec![0.0; alpha.len()];
                let mut pa2 = vec![0.0; pa.len()];
                let rep2 = b
                    .compute_on(&cloud.view(), &mesh, &mut SerialHalo, &mut alpha2, &mut pa2)
                    .unwrap();
                // The dense cloud's Gamma is 1 in every cell of this uniform box, so its
                // `conservative` and `paper` sweeps on the owned mesh are the uniform one,
                // whose sums differ from the face sweep's by round-off; every other case is
                // the same bits (`perClass` diffuses each of these diameters on its own, with
                // a Gamma that is not 1 everywhere).
                let label = format!("{form:?} with {n_coarse} coarse");
                let uniform = b.scratch.uniform_sweeps() > 0;
                assert_eq!(
                    uniform,
                    n_coarse == 200 && form != DiffusionForm::PerClass,
                    "{label}"
                );
                if uniform {
                    assert_close(&alpha, &alpha2, 1e-14, &label);
                    assert_close(&pa, &pa2, 1e-14, &label);
                    assert_eq!(rep.clipped_cells, rep2.clipped_cells);
                    assert_eq!(rep.particle_volume, rep2.particle_volume);
                    let max = (rep.max_solid_fraction, rep2.max_solid_fraction);
                    assert!((max.0 - max.1).abs() <= 1e-14 * max.0, "{label}: {max:?}");
                } else {
                    assert_eq!(alpha, alpha2, "{label}");
                    assert_eq!(pa, pa2);
                    assert_eq!(rep, rep2);
                }
                assert_eq!(a.gamma(), b.gamma());
                let n = m.volumes.len();
                let mut k1: Vec<f64> = (0..n).map(|c| if c % 5 == 0 { 3.0 } else { 0.0 }).collect();
                let mut u1: Vec<[f64; 3]> = (0..n).map(|c| [c as f64, 0.5, -1.0]).collect();
                let (mut k2, mut u2) = (k1.clone(), u1.clone());
                a.smooth_exchange(&m.topology(), &mut k1, &mut u1).unwrap();
                let before = b.scratch.uniform_sweeps();
                b.smooth_exchange_on(&mesh, &mut SerialHalo, &mut k2, &mut u2)
                    .unwrap();
                // `perClass` smooths the exchange fields with `conservative` over the union of
                // the classes' regions, here every cell: the uniform sweep too.
                let uniform = b.scratch.uniform_sweeps() > before;
                assert_eq!(uniform, n_coarse == 200);
                if uniform {
                    assert_close(&k1, &k2, 1e-14, &label);
                    let flat = |u: &[[f64; 3]]| u.iter().flatten().copied().collect::<Vec<_>>();
                    assert_close(&flat(&u1), &flat(&u2), 1e-14, &label);
                } else {
                    assert_eq!(k1, k2);
                    assert_eq!(u1, u2);
                }
            }
        }
    }

    /// |a_i - b_i| <= rel max_i |a_i| for every i.
    fn assert_close(a: &[f64], b: &[f64], rel: f64, label: &str) {
        assert_eq!(a.len(), b.len(), "{label}");
        let scale = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                (x - y).abs() <= rel * scale,
                "{label}, entry {i}: {x} vs {y}"
            );
        }
    }

    /// A scene of a few coarse particles apart (and two fine ones) on an owned serial mesh takes
    /// the composed path (unit responses, the kept Gamma): its voidage and exchange fields equal
    /// a fresh sweep's to round-off, step after step as the particles move, with the totals of Ksl
    /// and Ksl Us conserved and Us set to 0 wherever Ksl is 0 (also where it came in non-zero).
    #[test]
    fn composed_voidage_and_exchange_equal_the_sweep() {
        use crate::voidage::{DiffusionMesh, ProcessorFaces, SerialHalo};
        let m = BoxMesh::new(44, 40, 40, 0.01);
        let n = m.volumes.len();
        let mesh = DiffusionMesh::new(&m.topology(), &ProcessorFaces::default()).unwrap();
        for form in [DiffusionForm::Paper, DiffusionForm::Conservative] {
            let mut composed = DiffusionVoidage::new(0.05, 1.5, 0.2, 1, form).unwrap();
            // Steps: resting, one particle moved by a cell, all moved.
            for (step, shift) in [[0, 0, 0], [0, 0, 0], [1, 0, 0], [1, 1, 2]]
                .iter()
                .enumerate()
            {
                // The reference keeps nothing from step to step.
                let mut swept = DiffusionVoidage::new(0.05, 1.5, 0.2, 1, form).unwrap();
                swept.set_sweep_only(true);
                let mut cloud = Cloud::new();
                cloud.push(&m, [10 + shift[0], 10, 10], 0.02);
                cloud.push(&m, [32, 28 + shift[1], 12], 0.02);
                cloud.push(&m, [12, 30, 29 + shift[2]], 0.015);
                cloud.push(&m, [40, 4, 36], 0.001);
                cloud.push(&m, [2, 38, 2], 0.001);
                let label = format!("{form:?}, step {step}");
                let (mut a1, mut a2) = (vec![0.0; n], vec![0.0; n]);
                let (mut p1, mut p2) = (vec![0.0; 5], vec![0.0; 5]);
                let r1 = composed
                    .compute_on(&cloud.view(), &mesh, &mut SerialHalo, &mut a1, &mut p1)
                    .unwrap();
                let r2 = swept
                    .compute_on(&cloud.view(), &mesh, &mut SerialHalo, &mut a2, &mut p2)
                    .unwrap();
                assert!(
                    composed.scratch.responses_held() > 0,
                    "{label}: not composed"
                );
                assert_eq!(swept.scratch.responses_held(), 0);
                let off = |x: &[f64], y: &[f64]| {
                    x.iter()
                        .zip(y)
                        .fold(0.0_f64, |w, (a, b)| w.max((a - b).abs()))
                };
                assert!(
                    off(&a1, &a2) <= 1e-14,
                    "{label}: alpha off by {:e}",
                    off(&a1, &a2)
                );
                assert!(off(&p1, &p2) <= 1e-14, "{label}");
                assert!(conserved(&a1, &m.volumes, &r1) <= 1e-13, "{label}");
                assert_eq!(r1.particle_volume, r2.particle_volume);
                assert!(a1.iter().filter(|&&a| a < 1.0).count() > 1000, "{label}");

                // Ksl where the particles are; Us everywhere (stray where Ksl = 0).
                let mut k1 = vec![0.0; n];
                for (i, &c) in cloud.cells.iter().enumerate() {
                    k1[c as usize] = 5.0 + i as f64;
                }
                let mut u1: Vec<[f64; 3]> = (0..n).map(|c| [0.01 * c as f64, -0.2, 0.3]).collect();
                let (mut k2, mut u2) = (k1.clone(), u1.clone());
                let total = |k: &[f64], u: &[[f64; 3]], j: Option<usize>| -> f64 {
                    (0..n)
                        .map(|c| m.volumes[c] * k[c] * j.map_or(1.0, |j| u[c][j]))
                        .sum()
                };
                let before = [None, Some(0), Some(1), Some(2)].map(|j| total(&k1, &u1, j));
                composed
                    .smooth_exchange_on(&mesh, &mut SerialHalo, &mut k1, &mut u1)
                    .unwrap();
                swept
                    .smooth_exchange_on(&mesh, &mut SerialHalo, &mut k2, &mut u2)
                    .unwrap();
                let largest = k2.iter().fold(0.0_f64, |w, &k| w.max(k));
                assert!(
                    off(&k1, &k2) <= 1e-14 * largest,
                    "{label}: Ksl off by {:e}",
                    off(&k1, &k2)
                );
                assert!(
                    off(u1.as_flattened(), u2.as_flattened()) <= 1e-12,
                    "{label}: Us"
                );
                for (j, b) in [None, Some(0), Some(1), Some(2)].into_iter().zip(before) {
                    let after = total(&k1, &u1, j);
                    assert!(
                        (after - b).abs() <= 1e-13 * b.abs(),
                        "{label}, {j:?}: {after} against {b}"
                    );
                }
                for c in 0..n {
                    if k1[c] == 0.0 {
                        assert_eq!(u1[c], [0.0; 3], "{label}: Us where Ksl = 0, cell {c}");
                    }
                }
            }
        }
    }

    /// A model called step after step keeps the conductances of its last plan while the mesh
    /// and Gamma are the same: the result must equal a fresh model's to the bit when Gamma is
    /// unchanged, changed, and on another mesh of the same size.
    #[test]
    fn reused_conductances_equal_fresh_ones() {
        use crate::voidage::{DiffusionMesh, ProcessorFaces, SerialHalo};
        let meshes = [
            BoxMesh::new(20, 16, 12, 0.01),
            BoxMesh::new(20, 16, 12, 0.013),
        ];
        let diffusion_meshes: Vec<DiffusionMesh> = meshes
            .iter()
            .map(|m| DiffusionMesh::new(&m.topology(), &ProcessorFaces::default()).unwrap())
            .collect();
        let cloud_on = |m: &BoxMesh, seed: u64| {
            let mut rng = SplitMix64::new(seed);
            let mut cloud = Cloud::new();
            for _ in 0..12 {
                cloud.push(m, random_cell(&mut rng, m.dims), 0.02);
            }
            cloud
        };
        for form in FORMS {
            let mut reused = DiffusionVoidage::new(0.05, 1.5, 0.2, 1, form).unwrap();
            for (mesh, seed) in [(0, 1), (0, 1), (0, 2), (1, 2), (0, 1)] {
                let cloud = cloud_on(&meshes[mesh], seed);
                let n = meshes[mesh].volumes.len();
                let mut fresh = DiffusionVoidage::new(0.05, 1.5, 0.2, 1, form).unwrap();
                let (mut a1, mut a2) = (vec![0.0; n], vec![0.0; n]);
                let (mut p1, mut p2) = (vec![0.0; 12], vec![0.0; 12]);
                let dm = &diffusion_meshes[mesh];
                reused
                    .compute_on(&cloud.view(), dm, &mut SerialHalo, &mut a1, &mut p1)
                    .unwrap();
                fresh
                    .compute_on(&cloud.view(), dm, &mut SerialHalo, &mut a2, &mut p2)
                    .unwrap();
                assert_eq!(a1, a2, "{form:?}, mesh {mesh}, particles {seed}");
                assert!(a1.iter().any(|&a| a < 1.0 - 1e-3));
            }
        }
    }

    #[test]
    fn smooth_exchange_conserves_ksl_and_momentum() {
        let m = BoxMesh::new(9, 9, 9, 0.01);
        let mut cloud = Cloud::new();
        cloud.push(&m, [4, 4, 4], 0.015);
        let n = m.volumes.len();
        let mut rng = SplitMix64::new(9);
        for form in FORMS {
            let mut model = DiffusionVoidage::new(0.3, 2.0, 0.2, 1, form).unwrap();
            let topo = m.topology();
            let mut ksl = vec![0.0; n];
            let mut us = vec![[0.0; 3]; n];
            // Before any compute: no-op.
            assert_eq!(model.smooth_exchange(&topo, &mut ksl, &mut us), Ok(0));
            run(&mut model, &m, &cloud);
            for c in 0..n {
                if rng.unit() < 0.3 {
                    ksl[c] = rng.range(0.0, 1e4);
                    us[c] = rng.vec3(-1.0, 1.0);
                }
            }
            let sum_k = |k: &[f64]| k.iter().zip(&m.volumes).map(|(k, v)| k * v).sum::<f64>();
            let sum_ku = |k: &[f64], u: &[[f64; 3]], d: usize| {
                (0..n).map(|c| k[c] * u[c][d] * m.volumes[c]).sum::<f64>()
            };
            let (k0, m0) = (sum_k(&ksl), [0, 1, 2].map(|d| sum_ku(&ksl, &us, d)));
            let steps = model.smooth_exchange(&topo, &mut ksl, &mut us).unwrap();
            assert!(steps > 0);
            assert!((sum_k(&ksl) - k0).abs() < 1e-12 * k0);
            let scale: f64 = (0..n).map(|c| ksl[c] * m.volumes[c]).sum();
            for (d, before) in m0.iter().enumerate() {
                assert!((sum_ku(&ksl, &us, d) - before).abs() < 1e-12 * scale);
            }
            assert!(us.iter().flatten().all(|&u| (-1.0..=1.0).contains(&u)));
            let mut field = vec![1.0; n];
            model.smooth_cell_field(&topo, &mut field).unwrap();
            assert!(field.iter().all(|&x| x.is_finite()));
        }
    }

    /// The kept Gamma compares the coarse particles' cells only while sigma is that of the
    /// seeds held: the same cells with a larger diameter (more layers) make it again, the same
    /// call twice keeps it, and a particle that becomes fine drops its region; each Gamma
    /// equals a fresh model's.
    #[test]
    fn grid_transform_spreads_the_regions_as_the_face_relaxation() {
        let mut rng = SplitMix64::new(31);
        for (dims, seeds) in [
            ([9, 7, 5], 6),
            ([12, 1, 10], 4),
            ([30, 1, 1], 3),
            ([6, 6, 6], 40),
            // Lines longer than the transform lays out across: one by one.
            ([130, 3, 2], 12),
        ] {
            let m = BoxMesh::new(dims[0], dims[1], dims[2], 0.01);
            let topology = m.topology();
            let adjacency = CellFaces::new(&topology);
            let grid = adjacency.grid().expect("a box is a grid");
            let n = topology.n_cells();
            let mut start = vec![-1; n];
            for _ in 0..seeds {
                let c = rng.below(n as u64) as usize;
                start[c] = start[c].max(rng.below(9) as i32);
            }
            let mut relaxed = start.clone();
            relax(&topology, &mut relaxed);
            let mut transformed = start.clone();
            grid.spread_reach(&mut transformed);
            assert_eq!(transformed, relaxed, "{dims:?}");
        }
    }

    #[test]
    fn kept_gamma_follows_the_kernel_width_of_the_same_cells() {
        use crate::voidage::{DiffusionMesh, ProcessorFaces, SerialHalo};
        let m = BoxMesh::new(30, 30, 30, 0.01);
        let mesh = DiffusionMesh::new(&m.topology(), &ProcessorFaces::default()).unwrap();
        let cloud = |d: [f64; 2]| {
            let mut cloud = Cloud::new();
            cloud.push(&m, [5, 5, 5], d[0]);
            cloud.push(&m, [24, 20, 15], d[1]);
            cloud
        };
        let mut model =
            DiffusionVoidage::new(0.05, 1.0, 0.2, 1, DiffusionForm::Conservative).unwrap();
        let mut rebuilds = Vec::new();
        for d in [[0.01, 0.01], [0.02, 0.01], [0.02, 0.01], [0.02, 0.001]] {
            let cloud = cloud(d);
            let mut alpha = vec![0.0; m.volumes.len()];
            let mut pa = vec![0.0; 2];
            model
                .compute_on(&cloud.view(), &mesh, &mut SerialHalo, &mut alpha, &mut pa)
                .unwrap();
            let mut fresh =
                DiffusionVoidage::new(0.05, 1.0, 0.2, 1, DiffusionForm::Conservative).unwrap();
            fresh
                .compute_on(&cloud.view(), &mesh, &mut SerialHalo, &mut alpha, &mut pa)
                .unwrap();
            let differ = model
                .gamma()
                .iter()
                .zip(fresh.gamma())
                .filter(|(a, b)| a != b)
                .count();
            assert_eq!(
                differ, 0,
                "{d:?}: cells whose Gamma differs from a fresh model's"
            );
            rebuilds.push(model.gamma_origin.rebuilds);
        }
        let regions = |v: &[u64]| v.windows(2).map(|w| w[1] != w[0]).collect::<Vec<_>>();
        assert_eq!(regions(&rebuilds), [true, false, true], "{rebuilds:?}");
    }

    #[test]
    fn a_dense_scene_covered_by_blocks_gives_the_spread_regions_results() {
        use crate::voidage::{DiffusionMesh, ProcessorFaces};
        let m = BoxMesh::new(20, 18, 16, 0.01);
        let mesh = DiffusionMesh::new(&m.topology(), &ProcessorFaces::default()).unwrap();
        let mut rng = SplitMix64::new(17);
        // 900 coarse particles of d = 2 h, 300 of them moved to a random cell on the second call:
        // the regions cover the box, made again.
        let mut cells: Vec<[usize; 3]> = (0..900)
            .map(|_| random_cell(&mut rng, [20, 18, 16]))
            .collect();
        let mut model =
            DiffusionVoidage::new(0.05, 1.5, 0.2, 1, DiffusionForm::Conservative).unwrap();
        for call in 0..2 {
            if call == 1 {
                for c in cells.iter_mut().take(300) {
                    *c = random_cell(&mut rng, [20, 18, 16]);
                }
            }
            let (cloud, alpha, pa) = on_owned_mesh(&mut model, &m, &mesh, &cells, 0.02);
            assert_eq!(model.gamma_origin.covers_shown, call + 1, "call {call}");
            // The plain topology has no grid: its regions are spread face by face, and its
            // sub-steps are the face sweep's (the uniform sweep's differ by round-off).
            let mut spread =
                DiffusionVoidage::new(0.05, 1.5, 0.2, 1, DiffusionForm::Conservative).unwrap();
            let (expected, expected_pa, _) = run(&mut spread, &m, &cloud);
            assert_eq!(spread.gamma_origin.covers_shown, 0);
            assert_eq!(model.gamma(), spread.gamma(), "call {call}: Gamma");
            assert!(model.gamma().iter().all(|&g| g == GAMMA_DIFFUSE));
            assert_close(&alpha, &expected, 1e-13, "alpha_f");
            assert_close(&pa, &expected_pa, 1e-13, "particle alpha_f");
        }
    }

    #[test]
    fn regions_made_again_to_the_same_gamma_keep_its_version() {
        use crate::voidage::{DiffusionMesh, ProcessorFaces};
        let m = BoxMesh::new(12, 12, 12, 0.01);
        let mesh = DiffusionMesh::new(&m.topology(), &ProcessorFaces::default()).unwrap();
        // Eight coarse particles whose regions (12 layers) cover the box, then one of them a
        // cell further (the box still covered), then alone (its region ends inside the box).
        let corners: Vec<[usize; 3]> = (0..8)
            .map(|k| [2 + 7 * (k & 1), 2 + 7 * ((k >> 1) & 1), 2 + 7 * (k >> 2)])
            .collect();
        let mut moved = corners.clone();
        moved[0] = [3, 2, 2];
        let calls = [corners.clone(), moved, vec![corners[0]]];
        let mut model =
            DiffusionVoidage::new(0.05, 1.5, 0.2, 1, DiffusionForm::Conservative).unwrap();
        let mut seen = Vec::new();
        for cells in &calls {
            let (cloud, alpha, pa) = on_owned_mesh(&mut model, &m, &mesh, cells, 0.02);
            let mut fresh =
                DiffusionVoidage::new(0.05, 1.5, 0.2, 1, DiffusionForm::Conservative).unwrap();
            let (mut fresh_alpha, mut fresh_pa) = (alpha.clone(), pa.clone());
            fresh
                .compute_on(
                    &cloud.view(),
                    &mesh,
                    &mut SerialHalo,
                    &mut fresh_alpha,
                    &mut fresh_pa,
                )
                .unwrap();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&alpha), bits(&fresh_alpha), "{cells:?}: alpha_f");
            assert_eq!(bits(&pa), bits(&fresh_pa), "{cells:?}: particle alpha_f");
            assert_eq!(bits(model.gamma()), bits(fresh.gamma()), "{cells:?}: Gamma");
            let covered = model
                .gamma()
                .iter()
                .filter(|&&g| g == GAMMA_DIFFUSE)
                .count();
            let origin = &model.gamma_origin;
            seen.push((origin.rebuilds, origin.version, covered));
        }
        let n = m.volumes.len();
        let [(r0, v0, c0), (r1, v1, c1), (r2, v2, c2)] = seen[..] else {
            unreachable!()
        };
        assert_eq!((c0, c1), (n, n), "the box covered: {seen:?}");
        assert!(c2 < n, "a lone region ends inside the box: {seen:?}");
        assert_eq!((r1, v1), (r0 + 1, v0), "made again, same Gamma: {seen:?}");
        assert_eq!(r2, r1 + 1, "made again: {seen:?}");
        assert!(v2 > v1, "another Gamma, another version: {seen:?}");
    }
}

/// A decomposed run (two ranks on threads, exchanging through a barrier) gives the serial field.
#[cfg(test)]
mod parallel_tests {
    use super::*;
    use crate::test_util::{BoxMesh, SplitMix64};
    use std::sync::{Arc, Barrier, Mutex};

    struct ThreadHalo {
        rank: usize,
        barrier: Arc<Barrier>,
        slots: Arc<Mutex<[Vec<f64>; 2]>>,
    }

    impl ThreadHalo {
        fn swap(&mut self, mine: &[f64]) -> Vec<f64> {
            self.slots.lock().unwrap()[self.rank] = mine.to_vec();
            self.barrier.wait();
            let other = self.slots.lock().unwrap()[1 - self.rank].clone();
            self.barrier.wait();
            other
        }
    }

    impl Halo for ThreadHalo {
        fn exchange(&mut self, local: &[f64], remote: &mut [f64]) {
            remote.copy_from_slice(&self.swap(local));
        }
        fn reduce_max(&mut self, x: f64) -> f64 {
            x.max(self.swap(&[x])[0])
        }
        fn reduce_min(&mut self, x: f64) -> f64 {
            x.min(self.swap(&[x])[0])
        }
        fn reduce_max_in_place(&mut self, values: &mut [f64]) {
            let other = self.swap(values);
            for (v, o) in values.iter_mut().zip(other) {
                *v = v.max(o);
            }
        }
    }

    /// Rank `r` of the box split at i = split: (local mesh, global index of each local cell).
    fn sub_mesh(m: &BoxMesh, split: usize, r: usize) -> (DiffusionMesh, Vec<usize>) {
        let mine = |c: usize| usize::from(c % m.dims[0] >= split) == r;
        let global: Vec<usize> = (0..m.volumes.len()).filter(|&c| mine(c)).collect();
        let mut local = vec![-1_i32; m.volumes.len()];
        for (l, &g) in global.iter().enumerate() {
            local[g] = l as i32;
        }
        let (mut owner, mut neighbour, mut coeff) = (Vec::new(), Vec::new(), Vec::new());
        let (mut proc_cells, mut proc_coeff) = (Vec::new(), Vec::new());
        for f in 0..m.owner.len() {
            let (p, n) = (m.owner[f] as usize, m.neighbour[f] as usize);
            match (mine(p), mine(n)) {
                (true, true) => {
                    owner.push(local[p]);
                    neighbour.push(local[n]);
                    coeff.push(m.coefficient[f]);
                }
                (true, false) => {
                    proc_cells.push(local[p]);
                    proc_coeff.push(m.coefficient[f]);
                }
                (false, true) => {
                    proc_cells.push(local[n]);
                    proc_coeff.push(m.coefficient[f]);
                }
                (false, false) => {}
            }
        }
        let vols: Vec<f64> = global.iter().map(|&g| m.volumes[g]).collect();
        let sizes: Vec<f64> = global.iter().map(|&g| m.sizes[g]).collect();
        let topo = MeshTopology::new(&owner, &neighbour, &coeff, &vols, &sizes).unwrap();
        let procs = ProcessorFaces {
            cells: &proc_cells,
            coefficient: &proc_coeff,
        };
        (DiffusionMesh::new(&topo, &procs).unwrap(), global)
    }

    /// Runs `rank` on the two ranks of the box split at i = 4, each on a thread with its mesh,
    /// the global index of each local cell, the local index of each global cell (-1: the other
    /// rank's) and its halo; returns each rank's global cells and result.
    fn on_two_ranks<T: Send>(
        m: &BoxMesh,
        rank: impl Fn(&DiffusionMesh, &[usize], &[i32], &mut ThreadHalo) -> T + Sync,
    ) -> Vec<(Vec<usize>, T)> {
        let barrier = Arc::new(Barrier::new(2));
        let slots = Arc::new(Mutex::new([Vec::new(), Vec::new()]));
        std::thread::scope(|s| {
            let handles: Vec<_> = (0..2)
                .map(|r| {
                    let (mesh, global) = sub_mesh(m, 4, r);
                    let mut halo = ThreadHalo {
                        rank: r,
                        barrier: barrier.clone(),
                        slots: slots.clone(),
                    };
                    let rank = &rank;
                    let n_all = m.volumes.len();
                    s.spawn(move || {
                        let mut index = vec![-1_i32; n_all];
                        for (l, &g) in global.iter().enumerate() {
                            index[g] = l as i32;
                        }
                        let result = rank(&mesh, &global, &index, &mut halo);
                        (global, result)
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        })
    }

    /// Particle positions (m), radii (m) and global host cells.
    type Particles<'a> = (&'a [[f64; 3]], &'a [f64], &'a [i32]);

    /// `model`'s serial field of the particles on the whole box.
    fn serial_alpha(
        model: &mut DiffusionVoidage,
        m: &BoxMesh,
        (pos, radii, cells): Particles,
    ) -> Vec<f64> {
        let view = ParticleView::new(pos, pos, radii, cells).unwrap();
        let mut alpha = vec![0.0; m.volumes.len()];
        let mut pa = vec![0.0; pos.len()];
        model
            .compute(&view, &m.topology(), &mut alpha, &mut pa)
            .unwrap();
        alpha
    }

    /// `model`'s field of the same particles on one rank: their global host cells become this
    /// rank's through `index` (-1 where the other rank holds them).
    fn rank_alpha(
        model: &mut DiffusionVoidage,
        mesh: &DiffusionMesh,
        halo: &mut ThreadHalo,
        index: &[i32],
        (pos, radii, cells): Particles,
    ) -> Vec<f64> {
        let local: Vec<i32> = cells.iter().map(|&c| index[c as usize]).collect();
        let view = ParticleView::new(pos, pos, radii, &local).unwrap();
        let mut alpha = vec![0.0; mesh.n_cells()];
        let mut pa = vec![0.0; pos.len()];
        model
            .compute_on(&view, mesh, halo, &mut alpha, &mut pa)
            .unwrap();
        alpha
    }

    /// Each local cell's value against the serial field's at its global cell, to 1e-12.
    fn assert_serial_field(what: &str, global: &[usize], local: &[f64], serial: &[f64]) {
        for (l, &g) in global.iter().enumerate() {
            assert!(
                (local[l] - serial[g]).abs() < 1e-12,
                "{what}, cell {g}: {} against {}",
                local[l],
                serial[g]
            );
        }
    }

    /// Decomposed, the cover test settles Gamma only when every rank's own seeds cover its grid:
    /// coarse particles dense over the whole box take it on both ranks, the same particles
    /// with rank 1's half emptied take it on neither (rank 1 holds no seed, and rank 0's regions
    /// reach into it only through the spreading); both give the serial field.
    #[test]
    fn two_ranks_take_the_cover_test_together() {
        let m = BoxMesh::new(12, 8, 8, 0.01);
        let mut rng = SplitMix64::new(23);
        let dense: Vec<usize> = (0..400)
            .map(|_| rng.below(m.volumes.len() as u64) as usize)
            .collect();
        let half: Vec<usize> = dense.iter().copied().filter(|&c| c % 12 < 4).collect();
        let form = DiffusionForm::Conservative;
        for (scene, cells, both) in [("dense", &dense, true), ("half", &half, false)] {
            let pos: Vec<[f64; 3]> = cells.iter().map(|&c| m.centres[c]).collect();
            let radii = vec![0.01; cells.len()];
            let global_cells: Vec<i32> = cells.iter().map(|&c| c as i32).collect();
            let particles = (&pos[..], &radii[..], &global_cells[..]);
            let mut serial = DiffusionVoidage::new(0.05, 1.5, 0.2, 1, form).unwrap();
            let expected = serial_alpha(&mut serial, &m, particles);
            let results = on_two_ranks(&m, |mesh, _, index, halo| {
                let mut model = DiffusionVoidage::new(0.05, 1.5, 0.2, 1, form).unwrap();
                let a = rank_alpha(&mut model, mesh, halo, index, particles);
                (a, model.gamma_origin.covers_shown, model.gamma().to_vec())
            });
            for (rank, (global, (a, shown, gamma))) in results.iter().enumerate() {
                assert_eq!(
                    *shown,
                    u64::from(both),
                    "{scene}, rank {rank}: covers shown"
                );
                for (l, &g) in global.iter().enumerate() {
                    assert_eq!(gamma[l], serial.gamma()[g], "{scene}, rank {rank}: Gamma");
                }
                assert_serial_field(&format!("{scene}, rank {rank}"), global, a, &expected);
            }
        }
    }

    /// Decomposed, the Gamma held is kept only when no rank's seeds changed: a second call with
    /// the same particles keeps it on both ranks, and moving one coarse particle on rank 0
    /// rebuilds it on both (its region continues into rank 1); every call gives the serial field.
    #[test]
    fn two_ranks_keep_and_rebuild_gamma_together() {
        let m = BoxMesh::new(10, 6, 6, 0.01);
        let mut rng = SplitMix64::new(5);
        let mut pos = Vec::new();
        let mut cells = Vec::new();
        for _ in 0..30 {
            let c = m.cell(
                rng.below(10) as usize,
                rng.below(6) as usize,
                rng.below(6) as usize,
            );
            pos.push(m.centres[c]);
            cells.push(c as i32);
        }
        let radii: Vec<f64> = (0..30)
            .map(|n| if n < 10 { 0.008 } else { 0.0005 })
            .collect();
        // Particle 0 is coarse, on rank 0 (i = 3, next to the split at i = 4), then moved in y.
        let placed = |j: usize| {
            let (mut pos, mut cells) = (pos.clone(), cells.clone());
            let c = m.cell(3, j, 2);
            pos[0] = m.centres[c];
            cells[0] = c as i32;
            (pos, cells)
        };
        let calls = [placed(2), placed(2), placed(3)];
        let form = DiffusionForm::Conservative;
        let mut serial = DiffusionVoidage::new(0.05, 1.2, 0.2, 1, form).unwrap();
        let expected: Vec<Vec<f64>> = calls
            .iter()
            .map(|(pos, cells)| serial_alpha(&mut serial, &m, (pos, &radii, cells)))
            .collect();
        let results = on_two_ranks(&m, |mesh, _, index, halo| {
            let mut model = DiffusionVoidage::new(0.05, 1.2, 0.2, 1, form).unwrap();
            let mut out = Vec::new();
            for (pos, cells) in &calls {
                let a = rank_alpha(&mut model, mesh, halo, index, (pos, &radii, cells));
                out.push((a, model.gamma_origin.rebuilds));
            }
            out
        });
        for (rank, (global, out)) in results.iter().enumerate() {
            let rebuilds: Vec<u64> = out.iter().map(|(_, v)| *v).collect();
            assert_eq!(
                rebuilds[1], rebuilds[0],
                "rank {rank}: Gamma kept, {rebuilds:?}"
            );
            assert!(
                rebuilds[2] > rebuilds[1],
                "rank {rank}: Gamma rebuilt, {rebuilds:?}"
            );
            for (call, (a, _)) in out.iter().enumerate() {
                let what = format!("rank {rank}, call {call}");
                assert_serial_field(&what, global, a, &expected[call]);
            }
        }
    }

    #[test]
    fn two_ranks_give_the_serial_field() {
        let m = BoxMesh::new(10, 6, 6, 0.01);
        let mut rng = SplitMix64::new(21);
        let mut pos = Vec::new();
        let mut radii = Vec::new();
        let mut cells = Vec::new();
        for n in 0..80 {
            let ijk = [
                rng.below(10) as usize,
                rng.below(6) as usize,
                rng.below(6) as usize,
            ];
            let c = m.cell(ijk[0], ijk[1], ijk[2]);
            pos.push(m.centres[c]);
            radii.push(if n % 3 == 0 {
                0.008
            } else if n % 3 == 1 {
                0.011
            } else {
                0.0005
            });
            cells.push(c as i32);
        }
        for form in [
            DiffusionForm::Paper,
            DiffusionForm::Conservative,
            DiffusionForm::PerClass,
        ] {
            let mut serial = DiffusionVoidage::new(0.05, 1.2, 0.2, 2, form).unwrap();
            let alpha = serial_alpha(&mut serial, &m, (&pos, &radii, &cells));
            let mut ksl: Vec<f64> = (0..m.volumes.len()).map(|c| (c % 7) as f64).collect();
            let mut us: Vec<[f64; 3]> = (0..m.volumes.len())
                .map(|c| [c as f64, 1.0, -2.0])
                .collect();
            let (ksl0, us0) = (ksl.clone(), us.clone());
            serial
                .smooth_exchange(&m.topology(), &mut ksl, &mut us)
                .unwrap();

            let results = on_two_ranks(&m, |mesh, global, index, halo| {
                let mut model = DiffusionVoidage::new(0.05, 1.2, 0.2, 2, form).unwrap();
                let a = rank_alpha(&mut model, mesh, halo, index, (&pos, &radii, &cells));
                let mut k: Vec<f64> = global.iter().map(|&g| ksl0[g]).collect();
                let mut u: Vec<[f64; 3]> = global.iter().map(|&g| us0[g]).collect();
                model
                    .smooth_exchange_on(mesh, halo, &mut k, &mut u)
                    .unwrap();
                (a, k, u)
            });
            let mut max_diff = 0.0_f64;
            for (global, (a, k, u)) in results {
                for (l, &g) in global.iter().enumerate() {
                    max_diff = max_diff.max((a[l] - alpha[g]).abs());
                    max_diff = max_diff.max((k[l] - ksl[g]).abs() / 7.0);
                    max_diff = max_diff.max((u[l][0] - us[g][0]).abs() / 360.0);
                }
            }
            assert!(
                max_diff < 1e-12,
                "{form:?}: parallel differs from serial by {max_diff}"
            );
            assert!(serial.last_tau() > 0.0);
        }
    }
}
