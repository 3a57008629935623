//! A-priori accuracy and cost of the voidage models (issue 3 item 4).
//!
//! ```text
//! cargo run --release -p accuracy -- [--quick] [--out DIR] [--seed N] [--no-plot]
//!                                     [--write-packing DIR] [--sweeps N]
//! ```
//!
//! For random non-overlapping packings of equal spheres (periodic cube, solid fraction 0.1, 0.3,
//! 0.5; d/h = 0.1 ... 3) on a uniform box mesh, it compares `centre` (PCM), `divided` and
//! `diffusion` (each form, several bandwidths and step counts) with the exact sphere-cell overlap
//! (and with that overlap filtered by the model's own kernel) and times one call of each. Writes
//! `DIR/voidage-accuracy.md`, `.csv` and, with /usr/bin/python3 + matplotlib, `.png`.
//! `--write-packing DIR` also writes each packing (`DIR/packing-phi<phi>-ratio<d/h>.dat`, see
//! [`write_packing`]) so that the OpenFOAM utility `voidageAccuracyFoam` can evaluate the same
//! packings through the bridge (tools/voidage_accuracy_openfoam.py).
#![forbid(unsafe_code)]

mod coupling_step;
mod mesh;
mod packing;
mod reference;

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use coupling_core::voidage::{
    smooth_field, CentreVoidage, DiffusionForm, DiffusionScratch, DiffusionVoidage, DividedVoidage,
    SerialHalo, SATELLITES,
};
use coupling_core::{MeshView, ParticleView, Result};

use mesh::BoxMesh;
use packing::{lattice_order, pack, Rng};
use reference::exact_solid_fraction;

/// alphaMin used here: low, so that the unbounded maxima are visible and hardly anything clips.
const ALPHA_MIN: f64 = 0.01;
/// The bandwidth (in diameters) the OpenFOAM `diffusion` model uses by default.
const DEFAULT_BANDWIDTH: f64 = 1.5;
/// The form the OpenFOAM `diffusion` model uses by default (`docs/models.md`: chosen on the
/// Pareto front of the coupled runs).
const DEFAULT_FORM: DiffusionForm = DiffusionForm::Conservative;
const PHIS: [f64; 3] = [0.1, 0.3, 0.5];
const RATIOS: [f64; 6] = [0.1, 0.2, 0.5, 1.0, 2.0, 3.0];

struct Settings {
    quick: bool,
    out: PathBuf,
    seed: u64,
    plot: bool,
    packings: Option<PathBuf>,
    /// Monte Carlo sweeps of the packings at the target, after the compression (None: 10 with
    /// --quick, 30 without).
    sweeps: Option<usize>,
}

impl Settings {
    fn from_args() -> std::result::Result<Self, String> {
        let mut s = Self {
            quick: false,
            out: PathBuf::from("docs"),
            seed: 2023,
            plot: true,
            packings: None,
            sweeps: None,
        };
        let mut args = std::env::args().skip(1);
        while let Some(a) = args.next() {
            match a.as_str() {
                "--quick" => s.quick = true,
                "--no-plot" => s.plot = false,
                "--out" => s.out = PathBuf::from(args.next().ok_or("--out needs a folder")?),
                "--write-packing" => {
                    s.packings = Some(PathBuf::from(
                        args.next().ok_or("--write-packing needs a folder")?,
                    ));
                }
                "--sweeps" => {
                    s.sweeps = Some(
                        args.next()
                            .and_then(|v| v.parse().ok())
                            .ok_or("--sweeps needs an integer")?,
                    );
                }
                "--seed" => {
                    s.seed = args
                        .next()
                        .and_then(|v| v.parse().ok())
                        .ok_or("--seed needs an integer")?;
                }
                "-h" | "--help" => {
                    return Err(
                        "usage: accuracy [--quick] [--out DIR] [--seed N] [--no-plot] [--write-packing DIR] \
                         [--sweeps N]"
                            .into(),
                    )
                }
                other => return Err(format!("unknown argument '{other}' (try --help)")),
            }
        }
        Ok(s)
    }
    fn max_cells_per_side(&self) -> usize {
        if self.quick {
            20
        } else {
            30
        }
    }
    fn max_particles(&self) -> f64 {
        if self.quick {
            15_000.0
        } else {
            60_000.0
        }
    }
    fn sweeps(&self) -> usize {
        if let Some(n) = self.sweeps {
            n
        } else if self.quick {
            10
        } else {
            30
        }
    }
    fn reps(&self) -> usize {
        if self.quick {
            3
        } else {
            9
        }
    }
}

/// One voidage model setting.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Model {
    Centre,
    Divided,
    Diffusion {
        form: DiffusionForm,
        bandwidth: f64,
        steps: usize,
    },
}

impl Model {
    fn name(&self) -> String {
        match self {
            Self::Centre => "centre".into(),
            Self::Divided => "divided".into(),
            Self::Diffusion {
                form,
                bandwidth,
                steps,
            } => format!("diffusion {} b={bandwidth} N={steps}", form.name()),
        }
    }
    fn default_diffusion() -> Self {
        Self::Diffusion {
            form: DEFAULT_FORM,
            bandwidth: DEFAULT_BANDWIDTH,
            steps: 1,
        }
    }
}

/// One packing on one mesh.
struct Case {
    phi_target: f64,
    seed: u64,
    /// Fraction of the packing's Monte Carlo moves accepted (1 for random positions).
    acceptance: f64,
    /// Lattice order S of the packing ([`lattice_order`]; NaN for random positions).
    order: f64,
    ratio: f64,
    mesh: BoxMesh,
    positions: Vec<[f64; 3]>,
    radii: Vec<f64>,
    cells: Vec<i32>,
    /// Solid fraction of the packing, N V_p / L^3.
    phi: f64,
    exact: Vec<f64>,
    interior: Vec<usize>,
}

impl Case {
    fn view(&self) -> Result<ParticleView<'_>> {
        ParticleView::new(&self.positions, &self.positions, &self.radii, &self.cells)
    }
}

/// The largest interior solid fraction before bounding, or, when the model's own field is all
/// there is to read (`diffusion`) and it reaches 1 - alphaMin there, only that it was clipped.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
enum InteriorPeak {
    #[default]
    Unknown,
    Value(f64),
    Clipped,
}

impl InteriorPeak {
    fn markdown(self) -> String {
        match self {
            Self::Value(x) => fmt_g(x),
            Self::Clipped => format!("> {}", fmt_g(1.0 - ALPHA_MIN)),
            Self::Unknown => "-".into(),
        }
    }

    fn csv(self) -> String {
        match self {
            Self::Value(x) => format!("{x:e}"),
            Self::Clipped => "clipped".into(),
            Self::Unknown => String::new(),
        }
    }
}

#[derive(Debug, Clone, Default)]
struct Row {
    phi: f64,
    ratio: f64,
    cells: usize,
    particles: usize,
    model: String,
    max_solid: f64,
    /// Largest solid fraction of the interior cells before bounding (see [`interior_peak`]).
    max_solid_interior: InteriorPeak,
    conservation: f64,
    rms_exact: f64,
    rms_filtered: f64,
    rms_nominal: f64,
    rms_exact_nominal: f64,
    time_us: f64,
    ns_per_particle: f64,
    ns_per_cell: f64,
    substeps: usize,
}

fn build_case(
    s: &Settings,
    phi: f64,
    ratio: f64,
    seed: u64,
) -> std::result::Result<Case, packing::PackingError> {
    let h = 1e-3; // 1 mm cells; everything scales with h
    let d = ratio * h;
    let vp = std::f64::consts::PI / 6.0 * d * d * d;
    let n_fit = (s.max_particles() * vp / (phi * h * h * h)).cbrt().floor() as usize;
    let n = n_fit.clamp(6, s.max_cells_per_side());
    let l = n as f64 * h;
    let count = (phi * l * l * l / vp).round() as usize;
    let packing = pack(l, d, count, s.sweeps(), seed)?;
    let order = lattice_order(&packing);
    eprintln!(
        "  packing: {count} spheres, Monte Carlo acceptance {:.2}, lattice order {order:.2e}",
        packing.acceptance
    );
    let mesh = BoxMesh::new(n, h);
    let exact = exact_solid_fraction(&mesh, &packing);
    let margin = d.max(h);
    let interior = (0..mesh.n_cells())
        .filter(|&c| mesh.interior(c, margin))
        .collect();
    let cells = packing
        .centres
        .iter()
        .map(|&x| mesh.cell_of(x) as i32)
        .collect();
    Ok(Case {
        phi_target: phi,
        seed,
        acceptance: packing.acceptance,
        order,
        ratio,
        phi: count as f64 * vp / (l * l * l),
        radii: vec![0.5 * d; count],
        positions: packing.centres,
        cells,
        mesh,
        exact,
        interior,
    })
}

fn rms(cells: &[usize], a: impl Fn(usize) -> f64) -> f64 {
    if cells.is_empty() {
        return f64::NAN;
    }
    (cells.iter().map(|&c| a(c).powi(2)).sum::<f64>() / cells.len() as f64).sqrt()
}

/// Best of the repeated timings (the machine is shared: the minimum is the least disturbed).
fn best(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}

/// Neumaier-compensated sum (the conservation check must not measure its own round-off).
fn exact_sum(values: impl Iterator<Item = f64>) -> f64 {
    let (mut sum, mut c) = (0.0_f64, 0.0_f64);
    for v in values {
        let t = sum + v;
        c += if sum.abs() >= v.abs() {
            (sum - t) + v
        } else {
            (v - t) + sum
        };
        sum = t;
    }
    sum + c
}

/// State of one model for repeated calls.
struct Runner {
    centre: Option<CentreVoidage>,
    divided: Option<DividedVoidage>,
    diffusion: Option<DiffusionVoidage>,
    satellite_cells: Vec<i32>,
    points: [[f64; 3]; SATELLITES],
}

impl Runner {
    fn new(model: Model) -> Result<Self> {
        let mut r = Self {
            centre: None,
            divided: None,
            diffusion: None,
            satellite_cells: Vec::new(),
            points: [[0.0; 3]; SATELLITES],
        };
        match model {
            Model::Centre => r.centre = Some(CentreVoidage::new(ALPHA_MIN)?),
            Model::Divided => r.divided = Some(DividedVoidage::new(ALPHA_MIN)?),
            Model::Diffusion {
                form,
                bandwidth,
                steps,
            } => {
                r.diffusion = Some(DiffusionVoidage::new(
                    ALPHA_MIN,
                    bandwidth,
                    DiffusionVoidage::DEFAULT_SIZE_RATIO_THRESHOLD,
                    steps,
                    form,
                )?);
            }
        }
        Ok(r)
    }

    /// One coupling-step call; returns (max solid fraction before bounding, clipped volume).
    /// One call of the model. `view` and `dmesh` are made once per mesh, as the solver's own
    /// mesh is: neither model's time includes the checks of the mesh.
    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        mesh: &BoxMesh,
        view: &MeshView,
        dmesh: &coupling_core::voidage::DiffusionMesh,
        particles: &ParticleView,
        alpha: &mut [f64],
        pa: &mut [f64],
    ) -> Result<(f64, f64)> {
        let rep = if let Some(m) = &self.centre {
            m.compute(particles, view, alpha, pa)?
        } else if let Some(m) = &self.divided {
            // Locating the points is part of the model's cost (here: the box formula).
            self.satellite_cells
                .resize(SATELLITES * particles.len(), -1);
            for i in 0..particles.len() {
                m.satellites_of(particles, i, &mut self.points);
                for (k, p) in self.points.iter().enumerate() {
                    self.satellite_cells[SATELLITES * i + k] = mesh.cell_or_none(*p);
                }
            }
            m.compute(
                particles,
                &mesh.volumes,
                &self.satellite_cells,
                &[],
                alpha,
                pa,
            )?
        } else if let Some(m) = &mut self.diffusion {
            m.compute_on(particles, dmesh, &mut SerialHalo, alpha, pa)?
        } else {
            unreachable!("a runner holds one model")
        };
        Ok((rep.max_solid_fraction, rep.clipped_volume))
    }
}

/// Best time of `reps` calls of each model on `case`, s, the models called in turn so that
/// all see the same spells of the host (after one call each to warm up).
fn interleaved_times(case: &Case, models: &[Model], reps: usize) -> Result<Vec<f64>> {
    let mesh = &case.mesh;
    let dmesh = mesh.diffusion_mesh()?;
    let view = MeshView::new(&[], &mesh.volumes)?;
    let particles = case.view()?;
    let mut runners = models
        .iter()
        .map(|&m| Runner::new(m))
        .collect::<Result<Vec<_>>>()?;
    let mut alpha = vec![0.0; mesh.n_cells()];
    let mut pa = vec![0.0; particles.len()];
    let mut times = vec![f64::INFINITY; models.len()];
    for rep in 0..=reps {
        for (runner, time) in runners.iter_mut().zip(&mut times) {
            let t = Instant::now();
            runner.run(mesh, &view, &dmesh, &particles, &mut alpha, &mut pa)?;
            if rep > 0 {
                *time = time.min(t.elapsed().as_secs_f64());
            }
        }
    }
    Ok(times)
}

/// The largest solid fraction over the interior cells (at least max(d, h) from the walls) before
/// bounding. The box's walls cut through the periodic packing, and a particle crossing a wall
/// gives the shares that fall outside to its host cell (`divided`: the satellite points outside
/// the box), so the peak over all cells can come from the wall cells alone; the interior peak is
/// what a particle inside a mesh gets. For `centre` and `divided` it is summed here from the
/// models' definitions (the whole volume in the host cell; V_p / 29 at each satellite point's
/// cell, a point outside the box to the host cell): independent of the model code, and
/// not clipped. For `diffusion` the bounded field is read, which holds the value unless it
/// reached 1 - alphaMin.
fn interior_peak(case: &Case, model: Model, solid: &[f64]) -> Result<InteriorPeak> {
    if case.interior.is_empty() {
        // The cost scenes (random positions) have no interior statistics.
        return Ok(InteriorPeak::Unknown);
    }
    let mesh = &case.mesh;
    let particles = case.view()?;
    let deposit: Option<Vec<f64>> = match model {
        Model::Centre => {
            let mut v = vec![0.0; mesh.n_cells()];
            for i in 0..particles.len() {
                v[case.cells[i] as usize] += particles.volume(i);
            }
            Some(v)
        }
        Model::Divided => {
            let divided = DividedVoidage::new(ALPHA_MIN)?;
            let mut points = [[0.0; 3]; SATELLITES];
            let mut v = vec![0.0; mesh.n_cells()];
            for i in 0..particles.len() {
                divided.satellites_of(&particles, i, &mut points);
                let share = particles.volume(i) / SATELLITES as f64;
                for p in &points {
                    let c = mesh.cell_or_none(*p);
                    let c = if c < 0 { case.cells[i] } else { c };
                    v[c as usize] += share;
                }
            }
            Some(v)
        }
        Model::Diffusion { .. } => None,
    };
    let peak = match deposit {
        Some(v) => InteriorPeak::Value(
            case.interior
                .iter()
                .map(|&c| v[c] / mesh.volumes[c])
                .fold(0.0, f64::max),
        ),
        None => {
            let top = case.interior.iter().map(|&c| solid[c]).fold(0.0, f64::max);
            // Bounding writes alpha_f = alphaMin exactly, so a clipped cell reads 1 - alphaMin up
            // to the round-off of 1 - (1 - x).
            if top >= 1.0 - ALPHA_MIN - 1e-12 {
                InteriorPeak::Clipped
            } else {
                InteriorPeak::Value(top)
            }
        }
    };
    Ok(peak)
}

fn evaluate(case: &Case, model: Model, reps: usize) -> Result<Row> {
    let mesh = &case.mesh;
    let dmesh = mesh.diffusion_mesh()?;
    let view = MeshView::new(&[], &mesh.volumes)?;
    let particles = case.view()?;
    let mut runner = Runner::new(model)?;
    let mut alpha = vec![0.0; mesh.n_cells()];
    let mut pa = vec![0.0; particles.len()];
    let (max_solid, clipped) = runner.run(mesh, &view, &dmesh, &particles, &mut alpha, &mut pa)?;
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t = Instant::now();
        runner.run(mesh, &view, &dmesh, &particles, &mut alpha, &mut pa)?;
        times.push(t.elapsed().as_secs_f64());
    }
    let time = best(&times);
    let solid: Vec<f64> = alpha.iter().map(|a| 1.0 - a).collect();
    let v = mesh.h.powi(3);
    let vp_total = exact_sum((0..particles.len()).map(|i| particles.volume(i)));
    let in_cells = exact_sum(solid.iter().map(|s| s * v).chain(std::iter::once(clipped)));
    let conservation = (in_cells - vp_total).abs() / vp_total;

    // The exact overlap filtered by the model's kernel (its Gamma, tau and operator).
    let (filtered, substeps) = match (&mut runner.diffusion, model) {
        (Some(m), Model::Diffusion { form, steps, .. }) if m.last_tau() > 0.0 => {
            let mut f = case.exact.clone();
            let op = match form {
                DiffusionForm::Paper => DiffusionForm::Paper,
                _ => DiffusionForm::Conservative,
            };
            let mut scratch = DiffusionScratch::new();
            let n = smooth_field(
                &mesh.topology()?,
                m.gamma(),
                op,
                m.last_tau(),
                steps,
                &mut f,
                &mut scratch,
            )?;
            (f, n)
        }
        _ => (case.exact.clone(), 0),
    };
    let max_solid_interior = interior_peak(case, model, &solid)?;
    let cells = &case.interior;
    Ok(Row {
        phi: case.phi_target,
        ratio: case.ratio,
        cells: mesh.n_cells(),
        particles: particles.len(),
        model: model.name(),
        max_solid,
        max_solid_interior,
        conservation,
        rms_exact: rms(cells, |c| solid[c] - case.exact[c]),
        rms_filtered: rms(cells, |c| solid[c] - filtered[c]),
        rms_nominal: rms(cells, |c| solid[c] - case.phi),
        rms_exact_nominal: rms(cells, |c| case.exact[c] - case.phi),
        time_us: time * 1e6,
        ns_per_particle: time * 1e9 / particles.len() as f64,
        ns_per_cell: time * 1e9 / mesh.n_cells() as f64,
        substeps,
    })
}

fn variants(quick: bool) -> Vec<Model> {
    let forms = [
        DiffusionForm::Paper,
        DiffusionForm::Conservative,
        DiffusionForm::PerClass,
    ];
    let bands: &[f64] = if quick {
        &[0.5, 1.0, 1.5, 2.0]
    } else {
        &[0.5, 0.75, 1.0, 1.25, 1.5, 2.0]
    };
    let steps: &[usize] = if quick { &[1] } else { &[1, 4] };
    let mut v = Vec::new();
    for &form in &forms {
        for &bandwidth in bands {
            for &n in steps {
                if form != DiffusionForm::Paper && n != 1 {
                    continue;
                }
                v.push(Model::Diffusion {
                    form,
                    bandwidth,
                    steps: n,
                });
            }
        }
    }
    v
}

/// The cost case of the issue: 30k cells, 5k particles of d/h = `ratio` at random positions
/// (overlaps allowed: the cost does not depend on them; 5k spheres of d = 2h cannot fit into
/// 30k cells without overlap).
fn timing_case(ratio: f64, seed: u64) -> Case {
    let n = 31; // 29 791 cells
    let h = 1e-3;
    let mesh = BoxMesh::new(n, h);
    let l = n as f64 * h;
    let r = 0.5 * ratio * h;
    let mut rng = Rng::new(seed);
    let positions: Vec<[f64; 3]> = (0..5000)
        .map(|_| {
            [
                rng.range(r, l - r),
                rng.range(r, l - r),
                rng.range(r, l - r),
            ]
        })
        .collect();
    let cells = positions.iter().map(|&x| mesh.cell_of(x) as i32).collect();
    let vp = std::f64::consts::PI / 6.0 * (2.0 * r).powi(3);
    Case {
        phi_target: 5000.0 * vp / l.powi(3),
        seed,
        acceptance: 1.0,
        order: f64::NAN,
        ratio,
        phi: 5000.0 * vp / l.powi(3),
        exact: vec![0.0; mesh.n_cells()],
        interior: Vec::new(),
        radii: vec![r; 5000],
        positions,
        cells,
        mesh,
    }
}

/// Writes a packing as `DIR/packing-phi<phi>-ratio<d/h>.dat`: `#` header lines `# key value`
/// (phi_target, ratio, phi, cells_per_side, cell_edge, seed, acceptance, order: the box mesh is cells_per_side^3
/// cubes of edge cell_edge from the origin), then one particle per line, `x y z radius` in m,
/// in the shortest text that reads back to the same f64 (so both paths see identical input).
fn write_packing(dir: &std::path::Path, case: &Case) -> std::io::Result<PathBuf> {
    let path = dir.join(format!(
        "packing-phi{}-ratio{}.dat",
        case.phi_target, case.ratio
    ));
    let mut text = String::with_capacity(80 * case.positions.len() + 512);
    let _ = writeln!(
        text,
        "# voidage accuracy packing (cargo run -p accuracy -- --write-packing): x y z radius (m), \
         one particle per line\n# periodic packing of the cube [0, L]^3, L = cells_per_side x \
         cell_edge\n# phi_target {}\n# ratio {}\n# phi {}\n# cells_per_side {}\n# cell_edge {}\n\
         # seed {}\n# acceptance {}\n# order {}",
        case.phi_target,
        case.ratio,
        case.phi,
        case.mesh.n,
        case.mesh.h,
        case.seed,
        case.acceptance,
        case.order
    );
    for (x, r) in case.positions.iter().zip(&case.radii) {
        let _ = writeln!(text, "{} {} {} {}", x[0], x[1], x[2], r);
    }
    std::fs::write(&path, text)?;
    Ok(path)
}

fn fmt_g(x: f64) -> String {
    if x.is_nan() {
        "-".into()
    } else if x == 0.0 {
        "0".into()
    } else if x.abs() < 1e-3 || x.abs() >= 1e4 {
        format!("{x:.1e}")
    } else {
        format!("{x:.3}")
    }
}

fn table_header(out: &mut String) {
    out.push_str(
        "| solid fraction | d/h | cells | particles | model | max alpha_p | max alpha_p interior | conservation | RMS vs exact | RMS vs filtered exact | RMS vs nominal | wall us/step | ns/particle | ns/cell | sub-steps |\n",
    );
    out.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
}

fn table_row(out: &mut String, r: &Row) {
    let _ = writeln!(
        out,
        "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.0} | {:.1} | {:.2} | {} |",
        fmt_g(r.phi),
        r.ratio,
        r.cells,
        r.particles,
        r.model,
        fmt_g(r.max_solid),
        r.max_solid_interior.markdown(),
        fmt_g(r.conservation),
        fmt_g(r.rms_exact),
        fmt_g(r.rms_filtered),
        fmt_g(r.rms_nominal),
        r.time_us,
        r.ns_per_particle,
        r.ns_per_cell,
        r.substeps
    );
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    format!("{cpu}, {cores} cores (one used)")
}

fn main() {
    let settings = match Settings::from_args() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    if let Err(e) = run(&settings) {
        eprintln!("accuracy: {e}");
        std::process::exit(1);
    }
}

fn run(s: &Settings) -> std::result::Result<(), Box<dyn std::error::Error>> {
    let started = Instant::now();
    let mut rows = Vec::new();
    let mut variant_rows = Vec::new();
    let mut packings = Vec::new();
    let base = [Model::Centre, Model::Divided, Model::default_diffusion()];
    for (pi, &phi) in PHIS.iter().enumerate() {
        for (ri, &ratio) in RATIOS.iter().enumerate() {
            let case = build_case(s, phi, ratio, s.seed + (10 * pi + ri) as u64)?;
            packings.push(PackingRow {
                phi,
                ratio,
                particles: case.positions.len(),
                acceptance: case.acceptance,
                order: case.order,
            });
            eprintln!(
                "phi {phi} d/h {ratio}: {} cells, {} particles (packing phi {:.4}), {:.1} s",
                case.mesh.n_cells(),
                case.positions.len(),
                case.phi,
                started.elapsed().as_secs_f64()
            );
            if let Some(dir) = &s.packings {
                std::fs::create_dir_all(dir)?;
                eprintln!("  wrote {}", write_packing(dir, &case)?.display());
            }
            for &m in &base {
                rows.push(evaluate(&case, m, s.reps())?);
            }
            if phi >= 0.3 && ratio >= 1.0 {
                for m in variants(s.quick) {
                    variant_rows.push(evaluate(&case, m, s.reps())?);
                }
            }
        }
    }

    // Cost at the issue's size, interleaving the models; and with no coarse particle.
    let reps = if s.quick { 9 } else { 31 };
    let mut timing = Vec::new();
    for (ratio, models) in [
        (
            2.0,
            vec![Model::Centre, Model::Divided, Model::default_diffusion()],
        ),
        (0.1, vec![Model::Centre, Model::default_diffusion()]),
    ] {
        let case = timing_case(ratio, s.seed + 99);
        let times = interleaved_times(&case, &models, reps)?;
        for (m, time) in models.into_iter().zip(times) {
            let mut r = evaluate(&case, m, 0)?;
            r.rms_exact = f64::NAN;
            r.rms_filtered = f64::NAN;
            r.rms_nominal = f64::NAN;
            r.time_us = time * 1e6;
            r.ns_per_particle = time * 1e9 / r.particles as f64;
            r.ns_per_cell = time * 1e9 / r.cells as f64;
            timing.push(r);
        }
    }
    // The whole coupling step on the d/h = 2 cost scene.
    let step_costs = {
        let case = timing_case(2.0, s.seed + 99);
        let diffusion = Runner::new(Model::default_diffusion())?
            .diffusion
            .expect("a runner of a diffusion model holds it");
        coupling_step::measure(&case.mesh, &case.view()?, &diffusion, reps)?
    };

    std::fs::create_dir_all(&s.out)?;
    let csv_path = s.out.join("voidage-accuracy.csv");
    let mut csv = String::from(
        "phi,ratio,cells,particles,model,max_solid,conservation,rms_exact,rms_filtered,rms_nominal,rms_exact_nominal,time_us,ns_per_particle,ns_per_cell,substeps,max_solid_interior\n",
    );
    for r in rows.iter().chain(&variant_rows) {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{}",
            r.phi,
            r.ratio,
            r.cells,
            r.particles,
            r.model,
            r.max_solid,
            r.conservation,
            r.rms_exact,
            r.rms_filtered,
            r.rms_nominal,
            r.rms_exact_nominal,
            r.time_us,
            r.ns_per_particle,
            r.ns_per_cell,
            r.substeps,
            r.max_solid_interior.csv()
        );
    }
    std::fs::write(&csv_path, csv)?;

    let md = report(
        s,
        &packings,
        &rows,
        &variant_rows,
        &timing,
        &step_costs,
        started.elapsed().as_secs_f64(),
    );
    let md_path = s.out.join("voidage-accuracy.md");
    std::fs::write(&md_path, md)?;
    eprintln!("wrote {} and {}", md_path.display(), csv_path.display());

    if s.plot {
        let png = s.out.join("voidage-accuracy.png");
        let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("plot.py");
        match std::process::Command::new("/usr/bin/python3")
            .arg(&script)
            .arg(&csv_path)
            .arg(&png)
            .status()
        {
            Ok(st) if st.success() => eprintln!("wrote {}", png.display()),
            Ok(st) => eprintln!("plot.py failed ({st}); the table and CSV are written"),
            Err(e) => eprintln!("no plot ({e}); the table and CSV are written"),
        }
    }
    Ok(())
}

/// The whole coupling step on the d/h = 2 cost scene, stage by stage ([`coupling_step`]).
fn step_table(out: &mut String, costs: &[coupling_step::StepCost], diffusion: &str) {
    let (frames, travel) = (coupling_step::FRAMES, coupling_step::TRAVEL_PER_STEP);
    let _ = writeln!(
        out,
        "\n### The whole coupling step (the same scene, d/h = 2)\n\n\
         What the Rust core does per coupling step once the particles are located: the voidage \
         model (`diffusion` is {diffusion}), U and grad p at the particles, the drag \
         (ErgunWenYu) and pressure-gradient forces, and the exchange fields Ksl and Us (in the \
         last row also diffused like the voidage, `smoothExchange yes`, the model's default). Best \
         of the same repetitions, the pipelines interleaved. `sizeWeighted` is timed twice: \
         searched anew each step, and with each particle's candidate centres kept between steps \
         (as the coupled solver does; a list holds the centres within 1.25 r and is found again \
         when the particle has moved about a quarter radius); that row's stages are the mean \
         step of a cycle of {frames} whole steps in which every particle moves {travel} cells a \
         step, out and back. The two give the same values to the bit. The particles are in random order \
         with respect to the cells, as LIGGGHTS' tag order is after mixing; the solver's field \
         work and the hand-over to LIGGGHTS, the same for every model, are not included.\n\n\
         | pipeline | voidage us | interpolation us | forces us | exchange us | step us | x first row |\n\
         |---|---|---|---|---|---|---|"
    );
    let Some(stock) = costs.first() else {
        return;
    };
    for c in costs {
        let _ = writeln!(
            out,
            "| {} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.2} |",
            c.label,
            c.voidage_us,
            c.interpolation_us,
            c.forces_us,
            c.exchange_us,
            c.total_us(),
            c.total_us() / stock.total_us()
        );
    }
}

/// Worst max alpha_p over d/h = 1, 2, 3 at solid fraction 0.5, per bandwidth (the default
/// form, N = 1).
fn bandwidth_choice(out: &mut String, variants: &[Row]) {
    out.push_str("## Choice of the default bandwidth\n\n");
    out.push_str(
        "| b (diameters) | worst max alpha_p, solid fraction 0.5, d/h 1-3 | RMS vs nominal, d/h 2, solid fraction 0.5 | sub-steps at d/h 1 / 2 / 3 | wall us at d/h 2 |\n|---|---|---|---|---|\n",
    );
    let prefix = format!("diffusion {} b=", DEFAULT_FORM.name());
    let mut bands: Vec<f64> = Vec::new();
    for r in variants {
        if let Some(b) = r
            .model
            .strip_prefix(prefix.as_str())
            .and_then(|rest| rest.strip_suffix(" N=1"))
            .and_then(|b| b.parse().ok())
        {
            if !bands.contains(&b) {
                bands.push(b);
            }
        }
    }
    let mut chosen = None;
    for b in bands {
        let name = format!("{prefix}{b} N=1");
        let worst = [1.0, 2.0, 3.0]
            .iter()
            .filter_map(|&q| find(variants, 0.5, q, &name).map(|r| r.max_solid))
            .fold(0.0, f64::max);
        let at2 = find(variants, 0.5, 2.0, &name);
        let steps: Vec<String> = [1.0, 2.0, 3.0]
            .iter()
            .map(|&q| find(variants, 0.5, q, &name).map_or("-".into(), |r| r.substeps.to_string()))
            .collect();
        let _ = writeln!(
            out,
            "| {b} | {:.3} | {} | {} | {:.0} |",
            worst,
            at2.map_or("-".into(), |r| format!("{:.3}", r.rms_nominal)),
            steps.join(" / "),
            at2.map_or(f64::NAN, |r| r.time_us)
        );
        if chosen.is_none() && worst <= 0.74 {
            chosen = Some(b);
        }
    }
    let _ = writeln!(
        out,
        "\nThe smallest bandwidth that keeps alpha_p <= 0.74 at solid fraction 0.5 for every d/h \
         from 1 to 3 is b = {}; the OpenFOAM default is {DEFAULT_BANDWIDTH}. The number of \
         explicit sub-steps grows as (b d / h)^2 (about 1.7 (b d/h)^2), so a larger b costs \
         more. Explicit Euler sub-steps were kept over an implicit step or Runge-Kutta-Legendre \
         super-steps: all three give the exact kernel variance 2 tau, but the implicit and RKL \
         kernels are peaked (on a 1D grid, RKL1 with 8 stages leaves twice the Gaussian's peak), \
         and the peak is what must come down; explicit steps are also exactly conservative and \
         keep the field non-negative.\n",
        chosen.map_or("none of those tried".to_string(), |b| b.to_string())
    );
}

fn find<'a>(rows: &'a [Row], phi: f64, ratio: f64, model: &str) -> Option<&'a Row> {
    rows.iter()
        .find(|r| r.phi == phi && r.ratio == ratio && r.model == model)
}

/// One packing as reported: solid fraction, d/h, count, Monte Carlo acceptance, lattice order.
struct PackingRow {
    phi: f64,
    ratio: f64,
    particles: usize,
    acceptance: f64,
    order: f64,
}

fn packings_table(out: &mut String, packings: &[PackingRow]) {
    out.push_str(
        "## The packings\n\n*S* is the lattice order (largest |sum_j exp(i k x_j)|^2 / N^2 over \
         the axis-aligned k = 2 pi m / L, m = 1 ... 60): 1 for a perfect set of lattice planes, \
         about 5 S(k)/N for a random packing (the largest of 180 values of mean S(k)/N, with \
         the structure factor S(k) of order 1), so *N S* stays of order 1-20 for a random \
         packing and grows as N for a crystal. *Acceptance* is the fraction of all Monte Carlo \
         moves accepted (compression and the final sweeps).\n\n\
         | solid fraction | d/h | particles | acceptance | S | N S |\n|---|---|---|---|---|---|\n",
    );
    for p in packings {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {:.2} | {:.2e} | {:.1} |",
            p.phi,
            p.ratio,
            p.particles,
            p.acceptance,
            p.order,
            p.order * p.particles as f64
        );
    }
    let worst = packings.iter().map(|p| p.order).fold(0.0, f64::max);
    let _ = writeln!(out, "\nLargest S: {worst:.3}.\n");
}

fn report(
    s: &Settings,
    packings: &[PackingRow],
    rows: &[Row],
    variants: &[Row],
    timing: &[Row],
    step_costs: &[coupling_step::StepCost],
    seconds: f64,
) -> String {
    let mut out = String::new();
    let mut command = String::from("cargo run --release -p accuracy");
    if s.quick || s.sweeps.is_some() {
        command.push_str(" --");
    }
    if s.quick {
        command.push_str(" --quick");
    }
    if let Some(n) = s.sweeps {
        let _ = write!(command, " --sweeps {n}");
    }
    let diff = Model::default_diffusion().name();
    let _ = writeln!(out, "# Voidage accuracy and cost, a priori\n");
    let _ = writeln!(
        out,
        "Made by `{command}` (seed {}, {seconds:.0} s) on {}. Do not edit: rerun the command.\n",
        s.seed,
        machine()
    );
    out.push_str(
        "Random (amorphous) non-overlapping packings of equal spheres in a periodic cube \
         (random sequential addition at solid fraction 0.3, compressed to the target by \
         hard-sphere Monte Carlo with growing spheres, then Monte Carlo sweeps at the target; \
         lattice order per packing below) on a uniform box mesh of cubic cells of edge h, \
         zero-flux walls. The reference is the exact sphere-cell overlap (quadrature, at \
         least 16^3 points per sphere, scaled to conserve each sphere's volume exactly). \
         *Filtered exact* is that reference smoothed by the model's own kernel (its Gamma, tau \
         and operator): the part of the difference that is discretisation, not smoothing. RMS \
         values are over the interior cells (at least max(d, h) from the walls). *max alpha_p* is \
         the largest cell solid fraction before bounding (alphaMin 0.01 here), over every cell; \
         *max alpha_p interior* the same over the interior cells. The walls cut through the \
         periodic packing, and a particle crossing a wall gives the shares that fall outside the \
         box to its host cell (`divided`: its satellite points outside), so for `divided` the \
         first can come from the wall cells alone; the second is what a particle inside a mesh \
         gets (summed from the model's definition for `centre` and `divided`; read from the \
         bounded field for `diffusion`, `> 0.99` where that was clipped). *Conservation* is \
         |sum of cell solid volume + clipped volume - particle volume| / particle volume. Wall \
         time is the best of repeated calls of the Rust model alone (one core; for `divided` \
         including the location of the 29 points by the box formula; the mesh checked once, \
         not per call, for every model; in the cost section the models are called in turn); \
         the OpenFOAM stage adds the slice hand-over.\n\n",
    );

    // Checks of the issue.
    out.push_str("## What the issue asks\n\n");
    let mut checks = Vec::new();
    for &ratio in &[1.0, 2.0, 3.0] {
        if let (Some(c), Some(d)) = (
            find(rows, 0.5, ratio, "centre"),
            find(rows, 0.5, ratio, &diff),
        ) {
            checks.push(format!(
                "- solid fraction 0.5, d/h = {ratio}: {diff} max alpha_p = {:.3} (<= 0.74: {}), \
                 centre max = {:.3} (> 1: {})",
                d.max_solid,
                if d.max_solid <= 0.74 { "yes" } else { "NO" },
                c.max_solid,
                if c.max_solid > 1.0 { "yes" } else { "no" }
            ));
        }
    }
    for &phi in &PHIS {
        if let (Some(c), Some(d)) = (find(rows, phi, 2.0, "centre"), find(rows, phi, 2.0, &diff)) {
            checks.push(format!(
                "- d/h = 2, solid fraction {phi}: RMS deviation from nominal {:.3} ({diff}) vs \
                 {:.3} (centre), ratio {:.2} (<= 1/3: {})",
                d.rms_nominal,
                c.rms_nominal,
                d.rms_nominal / c.rms_nominal,
                if d.rms_nominal <= c.rms_nominal / 3.0 {
                    "yes"
                } else {
                    "NO"
                }
            ));
        }
    }
    let t = |ratio: f64, model: &str| {
        timing
            .iter()
            .find(|r| r.ratio == ratio && r.model == model)
            .map(|r| r.time_us)
    };
    if let (Some(tc), Some(td)) = (t(2.0, "centre"), t(2.0, &diff)) {
        checks.push(format!(
            "- cost, 29 791 cells, 5000 particles of d/h = 2: centre {tc:.0} us, {diff} {td:.0} \
             us per coupling step: {:.1} x centre for the voidage stage alone (<= 2 x: {}; \
             the PCM deposit and bounding alone cost what centre does, and each explicit \
             sub-step passes over every cell; within a whole coupled time step, DEM and the \
             fluid solve dominate)",
            td / tc,
            if td <= 2.0 * tc { "yes" } else { "no" }
        ));
    }
    if let [stock, rest @ ..] = step_costs {
        let ratios: Vec<String> = rest
            .iter()
            .map(|c| {
                format!(
                    "{} {:.0} us ({:.1} x)",
                    c.label,
                    c.total_us(),
                    c.total_us() / stock.total_us()
                )
            })
            .collect();
        checks.push(format!(
            "- the whole coupling step in the Rust core on that scene (voidage, U and grad p to \
             the particles, drag and pressure-gradient forces, exchange fields; table below): \
             {} {:.0} us, {} (<= 2 x: {})",
            stock.label,
            stock.total_us(),
            ratios.join(", "),
            rest.iter()
                .map(|c| if c.total_us() <= 2.0 * stock.total_us() {
                    "yes"
                } else {
                    "no"
                })
                .collect::<Vec<_>>()
                .join(" / ")
        ));
    }
    if let (Some(tc), Some(td)) = (t(0.1, "centre"), t(0.1, &diff)) {
        checks.push(format!(
            "- no coarse particle (5000 particles of d/h = 0.1, 29 791 cells): centre {tc:.0} us, \
             {diff} {td:.0} us ({:+.1} %: the diffusion is skipped)",
            100.0 * (td / tc - 1.0)
        ));
    }
    let worst = rows
        .iter()
        .chain(variants)
        .chain(timing)
        .map(|r| r.conservation)
        .fold(0.0, f64::max);
    checks.push(format!(
        "- volume conservation, every row: worst relative error {worst:.1e} (<= 1e-12: {})",
        if worst <= 1e-12 { "yes" } else { "NO" }
    ));
    out.push_str(&checks.join("\n"));
    out.push_str("\n\n");

    bandwidth_choice(&mut out, variants);
    packings_table(&mut out, packings);
    out.push_str("## All packings: centre, divided and the default diffusion\n\n");
    let _ = writeln!(
        out,
        "The RMS deviation of the exact overlap itself from the nominal fraction (the packing's \
         own structure at the cell scale) is in the CSV (`rms_exact_nominal`).\n"
    );
    table_header(&mut out);
    for r in rows {
        table_row(&mut out, r);
    }
    out.push_str("\n## Diffusion settings (solid fraction >= 0.3, d/h >= 1)\n\n");
    out.push_str(
        "`b` is the bandwidth in diameters (kernel standard deviation b d / sqrt 2 per \
         direction), `N` the minimum number of explicit sub-steps (`diffusionSteps`). With one \
         particle size `perClass` is `conservative`; with all particles coarse the Gamma region \
         covers the bed, so `paper` and `conservative` differ only where the region ends.\n\n",
    );
    table_header(&mut out);
    for r in variants {
        table_row(&mut out, r);
    }
    out.push_str(
        "\n## Cost at the issue's size (29 791 cells, 5000 particles, random positions)\n\n",
    );
    table_header(&mut out);
    for r in timing {
        table_row(&mut out, r);
    }
    step_table(&mut out, step_costs, &diff);
    out.push_str("\n![run time against error](voidage-accuracy.png)\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One particle of d = 2h on an 8^3 box: centred in an interior cell and, apart, crossing a
    /// wall. The wall particle's outside satellite points all go to its host cell, a wall cell,
    /// so it leaves the interior peak alone; in the interior one cell gets the centre and the
    /// eight inner diagonal points (0.651 r / sqrt 3 = 0.376 h from the centre): 9/29 of the
    /// particle, 1.30 of the cell. `centre` puts the whole particle, 4.19, in its cell.
    #[test]
    fn the_interior_peak_leaves_the_wall_cells_out() {
        let h = 1e-3;
        let mesh = BoxMesh::new(8, h);
        let d = 2.0 * h;
        let positions = vec![[4.5 * h, 4.5 * h, 4.5 * h], [0.1 * h, 1.5 * h, 6.5 * h]];
        let cells = positions.iter().map(|&x| mesh.cell_of(x) as i32).collect();
        let interior = (0..mesh.n_cells())
            .filter(|&c| mesh.interior(c, d))
            .collect();
        let case = Case {
            phi_target: 0.0,
            seed: 0,
            acceptance: 1.0,
            order: f64::NAN,
            ratio: 2.0,
            positions,
            radii: vec![0.5 * d; 2],
            cells,
            mesh,
            phi: 0.0,
            exact: vec![0.0; 512],
            interior,
        };
        let volume = std::f64::consts::PI / 6.0 * 8.0;
        let peak = |model| match interior_peak(&case, model, &[]).unwrap() {
            InteriorPeak::Value(x) => x,
            other => panic!("{other:?}"),
        };
        assert!((peak(Model::Divided) - 9.0 / 29.0 * volume).abs() < 1e-12);
        assert!((peak(Model::Centre) - volume).abs() < 1e-12);
        // Over every cell the wall particle's host cell holds more than the interior peak.
        let row = evaluate(&case, Model::Divided, 1).unwrap();
        assert!(
            row.max_solid > 9.0 / 29.0 * volume + 0.5,
            "{}",
            row.max_solid
        );
    }
}
