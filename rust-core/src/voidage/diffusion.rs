//! `diffusion`: PCM voidage smoothed by a pseudo-time diffusion for coarse particles
//! (paper eq 13-15, "virtual mass distribution function").

use super::bounding::{bound_in_place, particle_fluid_fractions, pcm_solid_fraction};
use super::smoothing::diffuse;
pub use super::smoothing::{
    smooth_field, DiffusionForm, DiffusionScratch, MeshTopology, MAX_SUBSTEPS, STABILITY_SAFETY,
};
use super::VoidageReport;
use crate::error::{check_finite, check_finite3, check_len, check_open, CouplingError, Result};
use crate::particles::ParticleView;

/// Gamma in cells where the field diffuses (near coarse particles).
pub const GAMMA_DIFFUSE: f64 = 1.0;
/// Gamma elsewhere: the field stays (almost) PCM.
pub const GAMMA_PCM: f64 = 1e-3;
/// Radius of the Gamma = 1 region around a coarse particle, in kernel standard deviations.
pub const REGION_SIGMAS: f64 = 3.0;
/// Diameters within this relative difference form one size class (`perClass`).
pub const CLASS_TOLERANCE: f64 = 1e-6;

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
/// a Cartesian mesh. Only internal faces carry flux, so sum_c a_c V_c is conserved to round-off.
///
/// **Bandwidth.** `paper` and `conservative` diffuse one field with the largest coarse diameter
/// on this rank; `perClass` diffuses each coarse size class with its own d. If no particle is
/// coarse the diffusion is skipped and the result is identical to `centre`.
///
/// **Bounding.** The result is bounded to [alpha_min, 1]; the removed solid volume is reported.
///
/// | Property | Description | Type | Required | Default |
/// |---|---|---|---|---|
/// | `alphaMin` | lower bound of alpha_f | scalar in (0, 1) | yes | - |
/// | `bandwidth` | kernel bandwidth b / d, b = sqrt(4 tau) | scalar > 0 | yes | - |
/// | `sizeRatioThreshold` | d / h_c from which a particle is coarse | scalar > 0 | no | 0.2 |
/// | `diffusionSteps` | minimum number of explicit sub-steps | integer >= 1 | no | 1 |
/// | `diffusionForm` | `paper`, `conservative` or `perClass` ([`DiffusionForm`]) | word | no | `paper` |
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
    reach: Vec<i32>,
    class_field: Vec<f64>,
    momentum: Vec<[f64; 3]>,
    class_of: Vec<usize>,
    classes: Vec<SizeClass>,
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
    /// [`CouplingError::OutOfRange`] naming `alphaMin`, `bandwidth`, `sizeRatioThreshold` or
    /// `diffusionSteps`.
    pub fn new(
        alpha_min: f64,
        bandwidth: f64,
        size_ratio_threshold: f64,
        steps: usize,
        form: DiffusionForm,
    ) -> Result<Self> {
        let alpha_min = check_open("alphaMin", alpha_min, 0.0, 1.0, "(0, 1)")?;
        let bandwidth = check_open("bandwidth", bandwidth, 0.0, f64::INFINITY, "(0, inf)")?;
        let size_ratio_threshold = check_open(
            "sizeRatioThreshold",
            size_ratio_threshold,
            0.0,
            f64::INFINITY,
            "(0, inf)",
        )?;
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
            reach: Vec::new(),
            class_field: Vec::new(),
            momentum: Vec::new(),
            class_of: Vec::new(),
            classes: Vec::new(),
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

    /// Pseudo-time tau (m^2) of the last [`DiffusionVoidage::compute`] (the largest one for
    /// `perClass`); 0 if the diffusion was skipped.
    #[must_use]
    pub fn last_tau(&self) -> f64 {
        self.last_tau
    }

    /// Explicit sub-steps taken by the last [`DiffusionVoidage::compute`] (summed over classes).
    #[must_use]
    pub fn last_substeps(&self) -> usize {
        self.last_substeps
    }

    /// Gamma per cell of the last [`DiffusionVoidage::compute`] (for `perClass`: the union of all
    /// coarse regions); empty before the first call.
    #[must_use]
    pub fn gamma(&self) -> &[f64] {
        &self.gamma
    }

    /// Writes alpha_f of every cell into `fluid_fraction` (length n_cells) and the host-cell fluid
    /// fraction of every particle into `particle_fluid_fraction` (length n_particles; 1 for
    /// particles not on this rank).
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`], [`CouplingError::InvalidCell`], the topology's errors,
    /// or [`CouplingError::TooManySubsteps`] (then `fluid_fraction` holds unspecified values).
    pub fn compute(
        &mut self,
        particles: &ParticleView,
        topology: &MeshTopology,
        fluid_fraction: &mut [f64],
        particle_fluid_fraction: &mut [f64],
    ) -> Result<VoidageReport> {
        topology.validate()?;
        particles.check_lengths()?;
        check_len(
            "particle_fluid_fraction",
            particles.len(),
            particle_fluid_fraction.len(),
        )?;
        let (particle_volume, located) =
            pcm_solid_fraction(particles, topology.cell_volumes, fluid_fraction)?;
        self.size_for(topology.n_cells(), particles.len());
        self.last_tau = 0.0;
        self.last_substeps = 0;

        let threshold = self.size_ratio_threshold;
        let coarse = |i: usize| is_coarse(particles, topology, threshold, i);
        let d_max = (0..particles.len())
            .filter(|&i| coarse(i))
            .map(|i| particles.diameter(i))
            .fold(0.0_f64, f64::max);
        if d_max > 0.0 {
            match self.form {
                DiffusionForm::Paper | DiffusionForm::Conservative => {
                    let tau = self.tau_for(d_max);
                    build_gamma(
                        particles,
                        topology,
                        tau,
                        coarse,
                        &mut self.reach,
                        &mut self.gamma,
                    );
                    self.last_substeps = diffuse(
                        topology,
                        &self.gamma,
                        self.form,
                        tau,
                        self.steps,
                        fluid_fraction,
                        &mut self.scratch,
                    )?;
                    self.last_tau = tau;
                }
                DiffusionForm::PerClass => self.per_class(particles, topology, fluid_fraction)?,
            }
        } else {
            self.gamma.fill(GAMMA_PCM);
        }

        let (clipped_volume, clipped_cells, max_solid_fraction) =
            bound_in_place(fluid_fraction, topology.cell_volumes, self.alpha_min);
        particle_fluid_fractions(particles, fluid_fraction, particle_fluid_fraction)?;
        Ok(VoidageReport {
            particle_volume,
            clipped_volume,
            clipped_cells,
            max_solid_fraction,
            located,
        })
    }

    /// Applies the diffusion of the last [`DiffusionVoidage::compute`] (same Gamma, tau and
    /// operator; `perClass` uses `conservative` with the union region and the largest tau) to a
    /// per-volume cell field, conserving sum_c V_c field_c. A no-op (returning 0) if the last
    /// compute skipped the diffusion. Returns the number of sub-steps.
    ///
    /// # Errors
    /// As [`smooth_field`]; [`CouplingError::LengthMismatch`] if `topology` is not the mesh of the
    /// last compute.
    pub fn smooth_cell_field(
        &mut self,
        topology: &MeshTopology,
        field: &mut [f64],
    ) -> Result<usize> {
        topology.validate()?;
        check_len("field", topology.n_cells(), field.len())?;
        check_finite("field", field)?;
        if self.last_tau == 0.0 {
            return Ok(0);
        }
        check_len("gamma", topology.n_cells(), self.gamma.len())?;
        diffuse(
            topology,
            &self.gamma,
            self.operator(),
            self.last_tau,
            self.steps,
            field,
            &mut self.scratch,
        )
    }

    /// Smooths the implicit exchange fields of [`exchange_fields`](crate::exchange_fields) like
    /// [`DiffusionVoidage::smooth_cell_field`]: Ksl (kg/(m^3 s)) and the momentum density Ksl Us
    /// are diffused, then Us = (Ksl Us) / Ksl (0 where Ksl = 0). Conserves sum_c V_c Ksl_c and
    /// sum_c V_c Ksl_c Us_c, hence the total fluid momentum source for a uniform U; each new Us is
    /// a weighted mean of old ones (the update has non-negative coefficients). Returns the number
    /// of sub-steps per field.
    ///
    /// # Errors
    /// As [`DiffusionVoidage::smooth_cell_field`]; [`CouplingError::InvalidValue`] for Ksl < 0.
    pub fn smooth_exchange(
        &mut self,
        topology: &MeshTopology,
        ksl: &mut [f64],
        us: &mut [[f64; 3]],
    ) -> Result<usize> {
        topology.validate()?;
        let n_cells = topology.n_cells();
        check_len("ksl", n_cells, ksl.len())?;
        check_len("us", n_cells, us.len())?;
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
        if self.last_tau == 0.0 {
            return Ok(0);
        }
        check_len("gamma", n_cells, self.gamma.len())?;
        self.size_for(n_cells, self.class_of.len());
        for ((m, &k), u) in self.momentum.iter_mut().zip(ksl.iter()).zip(us.iter()) {
            *m = [k * u[0], k * u[1], k * u[2]];
        }
        let op = self.operator();
        let (tau, steps) = (self.last_tau, self.steps);
        let substeps = diffuse(
            topology,
            &self.gamma,
            op,
            tau,
            steps,
            ksl,
            &mut self.scratch,
        )?;
        for d in 0..3 {
            for (x, m) in self.class_field.iter_mut().zip(&self.momentum) {
                *x = m[d];
            }
            diffuse(
                topology,
                &self.gamma,
                op,
                tau,
                steps,
                &mut self.class_field,
                &mut self.scratch,
            )?;
            for (x, m) in self.class_field.iter().zip(self.momentum.iter_mut()) {
                m[d] = *x;
            }
        }
        for ((u, &k), m) in us.iter_mut().zip(ksl.iter()).zip(&self.momentum) {
            let v = [m[0] / k, m[1] / k, m[2] / k];
            *u = if k > 0.0 && v.iter().all(|c| c.is_finite()) {
                v
            } else {
                [0.0; 3]
            };
        }
        Ok(substeps)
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
    fn size_for(&mut self, n_cells: usize, n_particles: usize) {
        if self.gamma.len() != n_cells {
            self.gamma.resize(n_cells, GAMMA_PCM);
            self.reach.resize(n_cells, -1);
            self.class_field.resize(n_cells, 0.0);
            self.momentum.resize(n_cells, [0.0; 3]);
        }
        if self.class_of.len() != n_particles {
            self.class_of.resize(n_particles, usize::MAX);
        }
    }

    /// `perClass`: PCM for the fine classes plus one conservative diffusion per coarse class.
    /// `total` holds the PCM solid fraction of all particles on entry and the result on exit.
    fn per_class(
        &mut self,
        particles: &ParticleView,
        topology: &MeshTopology,
        total: &mut [f64],
    ) -> Result<()> {
        let threshold = self.size_ratio_threshold;
        let coarse = |i: usize| is_coarse(particles, topology, threshold, i);
        let n_cells = topology.n_cells();

        // Classes in order of first appearance (deterministic).
        self.classes.clear();
        for i in 0..particles.len() {
            self.class_of[i] = usize::MAX;
            if particles.cells[i] < 0 {
                continue;
            }
            let d = particles.diameter(i);
            let k = match self
                .classes
                .iter()
                .position(|c| (d - c.diameter).abs() <= CLASS_TOLERANCE * c.diameter)
            {
                Some(k) => k,
                None => {
                    self.classes.push(SizeClass {
                        diameter: d,
                        coarse: false,
                    });
                    self.classes.len() - 1
                }
            };
            self.class_of[i] = k;
            if coarse(i) {
                self.classes[k].coarse = true;
            }
        }

        // Fine classes: PCM.
        total.fill(0.0);
        for i in 0..particles.len() {
            let k = self.class_of[i];
            if k != usize::MAX && !self.classes[k].coarse {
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
                if self.class_of[i] == k {
                    self.class_field[particles.cells[i] as usize] += particles.volume(i);
                }
            }
            for (x, v) in self.class_field.iter_mut().zip(topology.cell_volumes) {
                *x /= v;
            }
            let class_of = &self.class_of;
            build_gamma(
                particles,
                topology,
                tau,
                |i| class_of[i] == k && coarse(i),
                &mut self.reach,
                &mut self.gamma,
            );
            self.last_substeps += diffuse(
                topology,
                &self.gamma,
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
        // Gamma for smoothing other fields: union of the coarse regions, largest tau.
        build_gamma(
            particles,
            topology,
            tau_max,
            coarse,
            &mut self.reach,
            &mut self.gamma,
        );
        self.last_tau = tau_max;
        Ok(())
    }
}

/// `true` if particle `i` is on this rank and d / h_host >= threshold.
fn is_coarse(particles: &ParticleView, topology: &MeshTopology, threshold: f64, i: usize) -> bool {
    match usize::try_from(particles.cells[i]) {
        Ok(c) => particles.diameter(i) >= threshold * topology.cell_size[c],
        Err(_) => false,
    }
}

/// Gamma = 1 within the layers of the selected particles' regions, 0.001 elsewhere.
///
/// `reach[c]` = max over selected particles p of (layers_p - graph distance from host_p to c),
/// relaxed over the faces until no value changes (at most max layers sweeps).
fn build_gamma(
    particles: &ParticleView,
    topology: &MeshTopology,
    tau: f64,
    selected: impl Fn(usize) -> bool,
    reach: &mut [i32],
    gamma: &mut [f64],
) {
    let n_cells = topology.n_cells();
    let sigma = (2.0 * tau).sqrt();
    let limit = i32::try_from(n_cells).unwrap_or(i32::MAX);
    reach.fill(-1);
    let mut max_layers = 0;
    for i in (0..particles.len()).filter(|&i| selected(i)) {
        let c = particles.cells[i] as usize;
        let layers = (3.0_f64.sqrt() * REGION_SIGMAS * sigma / topology.cell_size[c]).ceil();
        let layers = if layers < f64::from(limit) {
            layers as i32
        } else {
            limit
        };
        reach[c] = reach[c].max(layers);
        max_layers = max_layers.max(layers);
    }
    for _ in 0..max_layers {
        let mut changed = false;
        for f in 0..topology.n_faces() {
            let (p, n) = (topology.owner[f] as usize, topology.neighbour[f] as usize);
            if reach[p] - 1 > reach[n] {
                reach[n] = reach[p] - 1;
                changed = true;
            } else if reach[n] - 1 > reach[p] {
                reach[p] = reach[n] - 1;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    for (g, &r) in gamma.iter_mut().zip(reach.iter()) {
        *g = if r >= 0 { GAMMA_DIFFUSE } else { GAMMA_PCM };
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
}
