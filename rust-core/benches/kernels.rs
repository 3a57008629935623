//! Kernel benchmarks of `coupling-core` (issue 5 item 1), with a stream-like memory-bandwidth
//! kernel in the same run.
//!
//! ```sh
//! cargo bench -p coupling-core --bench kernels                # full grid, ~10 min on 2 cores
//! COUPLING_BENCH_MAX_N=100000 cargo bench -p coupling-core --bench kernels   # N_p, N_c <= 1e5
//! COUPLING_BENCH_QUICK=1 cargo bench -p coupling-core --bench kernels        # N <= 1e4, smoke test
//! cargo bench -p coupling-core --bench kernels -- pcm         # one group (criterion filter)
//! cargo bench -p coupling-core --bench kernels -- grid_sweep  # grid against face sweep
//! /usr/bin/python3 rust-core/benches/report.py                # tables -> docs/performance.md
//! ```
//!
//! Scenes (seeded, `tests/common/mod.rs`): a box of cubic cells, h = 5 mm, N_c = 1e4 (25x20x20),
//! 1e5 (50x50x40) or 1e6 (100^3); N_p particles uniformly at random in it, listed in random order
//! with respect to their cells (as LIGGGHTS' tag order is after mixing), a binary mixture with
//! every 10th particle coarse (d / h = 2) and the rest fine (d / h = 0.15, below the default
//! `sizeRatioThreshold` 0.2). Fluid velocity, alpha_f, grad p and Du/Dt per cell are random.
//! Only the kernel call is timed; inputs and outputs are allocated once per scene.
//!
//! Besides criterion's own files, the run writes `kernels-meta.json` into every benchmark's
//! folder `target/criterion/<group>/<id>/`: N_p, N_c, the bytes-moved model (per particle and
//! per cell, explained in `basis`), the working set, for diffusion the sub-steps taken, the
//! machine, the bench arguments and the load average when the benchmark finished. `report.py`
//! joins it with criterion's `new/estimates.json`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::fmt::Write as _;
use std::hint::black_box;
use std::time::Duration;

use common::{moving_frames, random_cloud, satellite_cells, BoxMesh, Cloud, SplitMix64};
use coupling_core::diagnostics;
use coupling_core::forces::VirtualMass;
use coupling_core::interpolation::CandidateLists;
use coupling_core::particles::sphere_volume;
use coupling_core::voidage::SATELLITES;
use coupling_core::{
    cell_value_scalar, cell_value_vector, compute_forces, exchange_fields, CellCentreIndex,
    CentreVoidage, DiffusionForm, DiffusionVoidage, DividedVoidage, ErgunWenYu, FluidAtParticles,
    FluidProperties, ForceModel, ForceOutputs, ParticleView, SizeWeighted,
};
use criterion::{BatchSize, BenchmarkId, Criterion, Throughput};

/// Cell edge, m.
const H: f64 = 5e-3;
/// d / h of the fine and the coarse particles; every `COARSE_EVERY`-th particle is coarse.
const FINE: f64 = 0.15;
const COARSE: f64 = 2.0;
const COARSE_EVERY: usize = 10;
/// Diffusion settings of the benchmarks: bandwidth b / d = 1 (tau = h^2 for d / h = 2, 7
/// sub-steps by the stability limit), alphaMin 0.3, threshold 0.2.
const BANDWIDTH: f64 = 1.0;
const ALPHA_MIN: f64 = 0.3;
/// Stream arrays, doubles.
const STREAM_N: usize = 100_000_000;

const PARTICLE_COUNTS: [usize; 4] = [1_000, 10_000, 100_000, 1_000_000];
const CELL_COUNTS: [usize; 3] = [10_000, 100_000, 1_000_000];

fn dims_for(n_cells: usize) -> [usize; 3] {
    match n_cells {
        10_000 => [25, 20, 20],
        100_000 => [50, 50, 40],
        1_000_000 => [100, 100, 100],
        n => {
            let e = (n as f64).cbrt().round() as usize;
            [e, e, e]
        }
    }
}

/// Largest N_p and N_c to run: `COUPLING_BENCH_MAX_N` (default 1e6), 1e4 with
/// `COUPLING_BENCH_QUICK`.
fn max_n() -> usize {
    if quick() {
        return 10_000;
    }
    std::env::var("COUPLING_BENCH_MAX_N")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .map_or(1_000_000, |x| x as usize)
}

fn quick() -> bool {
    std::env::var_os("COUPLING_BENCH_QUICK").is_some_and(|v| v != "0")
}

fn stream_n() -> usize {
    if quick() {
        STREAM_N / 10
    } else {
        STREAM_N
    }
}

fn label(n: usize) -> String {
    let e = (n as f64).log10();
    if (e - e.round()).abs() < 1e-9 {
        format!("1e{}", e.round() as i32)
    } else {
        n.to_string()
    }
}

fn id(np: usize, nc: usize) -> String {
    format!("np{}_nc{}", label(np), label(nc))
}

// ---------------------------------------------------------------------------------------------
// Metadata for the report
// ---------------------------------------------------------------------------------------------

/// Bytes-moved model of one benchmark: `per_particle * N_p + per_cell * N_c` bytes per call,
/// counting every pass over an array separately (no reuse between passes assumed), 8 bytes per
/// gathered / scattered double (not the 64-byte line a random access really costs), stores as
/// one transfer (no write-allocate). Working set: bytes of the distinct arrays touched.
struct Entry {
    group: String,
    id: String,
    np: usize,
    nc: usize,
    per_particle: f64,
    per_cell: f64,
    working_set: f64,
    substeps: usize,
    basis: &'static str,
}

#[derive(Default)]
struct Meta {
    notes: Vec<(String, String)>,
}

impl Meta {
    /// Writes `kernels-meta.json` next to criterion's files of this benchmark
    /// (`target/criterion/<group>/<id>/`), with the run notes and the load average now.
    #[allow(clippy::too_many_arguments)]
    fn add(
        &mut self,
        group: &str,
        id: &str,
        np: usize,
        nc: usize,
        per_particle: f64,
        per_cell: f64,
        working_set: f64,
        substeps: usize,
        basis: &'static str,
    ) {
        let e = Entry {
            group: group.into(),
            id: id.into(),
            np,
            nc,
            per_particle,
            per_cell,
            working_set,
            substeps,
            basis,
        };
        if !selected(&format!("{}/{}", e.group, e.id)) {
            return; // filtered out: criterion did not run it, keep its earlier metadata
        }
        let Some(dir) = criterion_dir() else {
            eprintln!("kernels: cannot locate target/criterion; metadata not written");
            return;
        };
        let mut s = String::from("{\n");
        for (key, value) in &self.notes {
            let _ = writeln!(s, "  \"{}\": \"{}\",", esc(key), esc(value));
        }
        let _ = writeln!(
            s,
            "  \"load_after\": \"{}\",\n  \"group\": \"{}\",\n  \"id\": \"{}\",\n  \"np\": {},\n  \
             \"nc\": {},\n  \"bytes_per_particle\": {},\n  \"bytes_per_cell\": {},\n  \
             \"working_set\": {},\n  \"substeps\": {},\n  \"basis\": \"{}\"\n}}",
            esc(&loadavg()),
            esc(&e.group),
            esc(&e.id),
            e.np,
            e.nc,
            e.per_particle,
            e.per_cell,
            e.working_set,
            e.substeps,
            esc(e.basis)
        );
        let dir = dir.join(&e.group).join(&e.id);
        let path = dir.join("kernels-meta.json");
        if let Err(err) = std::fs::create_dir_all(&dir).and_then(|()| std::fs::write(&path, s)) {
            eprintln!("kernels: cannot write {}: {err}", path.display());
        }
    }
}

/// `true` unless a criterion filter (the first argument that is not a flag) excludes `id`.
/// Criterion treats the filter as a regex; a substring test covers the plain names used here.
fn selected(id: &str) -> bool {
    let mut args = std::env::args().skip(1);
    let mut filter = None;
    while let Some(a) = args.next() {
        if a == "--bench" || a == "--quick" || a == "--exact" {
            continue;
        }
        if a.starts_with("--") {
            args.next(); // an option with a value (e.g. --sample-size 10)
            continue;
        }
        filter = Some(a);
        break;
    }
    filter.is_none_or(|f| id.contains(&f))
}

fn esc(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

/// `<target>/criterion`, from the bench executable at `<target>/release/deps/kernels-*`.
fn criterion_dir() -> Option<std::path::PathBuf> {
    if let Some(home) = std::env::var_os("CRITERION_HOME") {
        return Some(home.into());
    }
    let exe = std::env::current_exe().ok()?;
    Some(exe.parent()?.parent()?.parent()?.join("criterion"))
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.trim().to_owned())
        .unwrap_or_default()
}

/// FNV-1a hash of `rust-core/src` (paths and contents, sorted) when the run started: which
/// version of the kernels the numbers belong to, as `src/` is edited while the tree is dirty.
fn src_hash() -> String {
    fn walk(dir: &std::path::Path, files: &mut Vec<std::path::PathBuf>) {
        if let Ok(rd) = std::fs::read_dir(dir) {
            for e in rd.flatten() {
                let p = e.path();
                if p.is_dir() {
                    walk(&p, files);
                } else {
                    files.push(p);
                }
            }
        }
    }
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    walk(&root, &mut files);
    files.sort();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for f in &files {
        let rel = f
            .strip_prefix(&root)
            .unwrap_or(f)
            .to_string_lossy()
            .into_owned();
        for b in rel.bytes().chain(std::fs::read(f).unwrap_or_default()) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    format!("{h:016x} ({} files)", files.len())
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_owned())
        })
        .unwrap_or_default()
}

// ---------------------------------------------------------------------------------------------
// Scenes
// ---------------------------------------------------------------------------------------------

struct Fields {
    u: Vec<[f64; 3]>,
    alpha: Vec<f64>,
    grad_p: Vec<[f64; 3]>,
    dudt: Vec<[f64; 3]>,
}

fn cell_fields(n: usize, seed: u64) -> Fields {
    let mut rng = SplitMix64::new(seed);
    Fields {
        u: (0..n).map(|_| rng.vec3(-1.0, 1.0)).collect(),
        alpha: (0..n).map(|_| rng.range(0.4, 1.0)).collect(),
        grad_p: (0..n).map(|_| rng.vec3(-1e3, 1e3)).collect(),
        dudt: (0..n).map(|_| rng.vec3(-5.0, 5.0)).collect(),
    }
}

fn cloud(mesh: &BoxMesh, np: usize) -> Cloud {
    let mut rng = SplitMix64::new(0x5EED ^ np as u64 ^ ((mesh.n_cells() as u64) << 32));
    random_cloud(mesh, np, FINE, COARSE, COARSE_EVERY, &mut rng)
}

/// Fluid quantities at the particles by cell value.
fn at_particles(cloud: &Cloud, f: &Fields) -> Fields {
    let n = cloud.len();
    let mut at = Fields {
        u: vec![[0.0; 3]; n],
        alpha: vec![0.0; n],
        grad_p: vec![[0.0; 3]; n],
        dudt: vec![[0.0; 3]; n],
    };
    cell_value_vector(&cloud.cells, &f.u, &mut at.u).unwrap();
    cell_value_scalar(&cloud.cells, &f.alpha, &mut at.alpha).unwrap();
    cell_value_vector(&cloud.cells, &f.grad_p, &mut at.grad_p).unwrap();
    cell_value_vector(&cloud.cells, &f.dudt, &mut at.dudt).unwrap();
    at
}

/// Mean number of cell centres the sizeWeighted search examines per particle, buckets it
/// visits, and centres inside the sphere, over a sample of particles: replicates the bucket
/// grid of `CellCentreIndex::new` (origin at the lowest centre, cubic buckets of
/// `bucket_size()`), for the bytes model only.
fn size_weighted_work(mesh: &BoxMesh, index: &CellCentreIndex, cloud: &Cloud) -> (f64, f64, f64) {
    let hb = index.bucket_size();
    let lo = [0.5 * mesh.h[0], 0.5 * mesh.h[1], 0.5 * mesh.h[2]];
    let ext = [0, 1, 2].map(|a| (mesh.dims[a] - 1) as f64 * mesh.h[a]);
    let dims = ext.map(|e| (e / hb).floor() as usize + 1);
    let bucket = |a: usize, x: f64| (((x - lo[a]) / hb).floor().max(0.0) as usize).min(dims[a] - 1);
    let mut count = vec![0u32; dims[0] * dims[1] * dims[2]];
    for c in &mesh.centres {
        let b = [0, 1, 2].map(|a| bucket(a, c[a]));
        count[b[0] + dims[0] * (b[1] + dims[1] * b[2])] += 1;
    }
    let sample = cloud.len().min(20_000);
    let (mut examined, mut buckets, mut inside) = (0.0, 0.0, 0.0);
    let mut w = Vec::new();
    for i in 0..sample {
        let (x, r) = (cloud.positions[i], cloud.radii[i]);
        let l = [0, 1, 2].map(|a| bucket(a, x[a] - r));
        let u = [0, 1, 2].map(|a| bucket(a, x[a] + r));
        for k in l[2]..=u[2] {
            for j in l[1]..=u[1] {
                for ii in l[0]..=u[0] {
                    examined += f64::from(count[ii + dims[0] * (j + dims[1] * k)]);
                    buckets += 1.0;
                }
            }
        }
        SizeWeighted::weights(index, x, r, &mut w).unwrap();
        inside += w.len() as f64;
    }
    let s = sample.max(1) as f64;
    (examined / s, buckets / s, inside / s)
}

// ---------------------------------------------------------------------------------------------
// Benchmarks
// ---------------------------------------------------------------------------------------------

/// Kernels whose cost has a per-particle and a per-cell part: the full N_p x N_c grid.
fn grid(c: &mut Criterion, meta: &mut Meta) {
    let max = max_n();
    let fluid = FluidProperties::new(1000.0, 1e-6).unwrap();
    for &nc in CELL_COUNTS.iter().filter(|&&n| n <= max) {
        let mesh = BoxMesh::cubic(dims_for(nc), H);
        let view = mesh.view();
        let index = CellCentreIndex::new(&mesh.centres).unwrap();
        let f = cell_fields(nc, 11);
        for &np in PARTICLE_COUNTS.iter().filter(|&&n| n <= max) {
            let cl = cloud(&mesh, np);
            let p = cl.view();
            let bid = id(np, nc);
            let (npf, ncf) = (np as f64, nc as f64);
            let mut alpha = vec![0.0; nc];
            let mut pa = vec![0.0; np];

            let pcm = CentreVoidage::new(ALPHA_MIN).unwrap();
            let mut g = c.benchmark_group("pcm");
            g.throughput(Throughput::Elements(np as u64));
            g.bench_function(BenchmarkId::from_parameter(&bid), |b| {
                b.iter(|| black_box(pcm.compute(&p, &view, &mut alpha, &mut pa).unwrap()));
            });
            g.finish();
            meta.add(
                "pcm", &bid, np, nc, 52.0, 64.0, 20.0 * npf + 16.0 * ncf, 0,
                "per particle: host-cell check 4, accumulate 4 + 8 + 16 (scatter RMW), particle alpha 4 + 8 + 8; \
                 per cell: zero 8, divide 16 + 8, largest solid fraction 8, bound 16 + 8",
            );

            let divided = DividedVoidage::new(ALPHA_MIN).unwrap();
            let sat = satellite_cells(&divided, &mesh, &cl);
            let mut g = c.benchmark_group("divided");
            g.throughput(Throughput::Elements(np as u64));
            g.bench_function(BenchmarkId::from_parameter(&bid), |b| {
                b.iter(|| {
                    black_box(
                        divided
                            .compute(&p, &mesh.volumes, &sat, &[], &mut alpha, &mut pa)
                            .unwrap(),
                    )
                });
            });
            g.finish();
            drop(sat);
            meta.add(
                "divided", &bid, np, nc, 748.0, 64.0,
                (20.0 + 4.0 * SATELLITES as f64) * npf + 16.0 * ncf, 0,
                "per particle: host check 4, satellite-cell check 116, deposit 8 + 4 + 116 + 29 x 16 (scatter RMW) + host 16, \
                 particle alpha 20; per cell as pcm (satellite location by the caller not timed)",
            );

            let mut u = vec![[0.0; 3]; np];
            let mut g = c.benchmark_group("cell_value");
            g.throughput(Throughput::Elements(np as u64));
            g.bench_function(BenchmarkId::from_parameter(&bid), |b| {
                b.iter(|| {
                    cell_value_vector(&cl.cells, &f.u, &mut u).unwrap();
                    black_box(&u);
                });
            });
            g.finish();
            meta.add(
                "cell_value",
                &bid,
                np,
                nc,
                80.0,
                0.0,
                28.0 * npf + 24.0 * ncf,
                0,
                "vector field: check pass 4 + 24 (gather), copy pass 4 + 24 (gather) + 24 (store)",
            );

            let (examined, buckets, inside) = size_weighted_work(&mesh, &index, &cl);
            let sw_bytes = 4.0
                + 4.0
                + 8.0
                + 24.0
                + 24.0
                + 16.0 * buckets
                + 32.0 * examined
                + 24.0 * inside.max(1.0);
            let mut g = c.benchmark_group("size_weighted");
            g.throughput(Throughput::Elements(np as u64));
            g.bench_function(BenchmarkId::from_parameter(&bid), |b| {
                b.iter(|| {
                    SizeWeighted::interpolate_vector(&p, &index, &f.u, &mut u).unwrap();
                    black_box(&u);
                });
            });
            g.finish();
            meta.notes.push((
                format!("size_weighted/{bid}"),
                format!(
                    "per particle: {buckets:.2} buckets, {examined:.2} centres examined, \
                     {inside:.2} inside (sample mean)"
                ),
            ));
            meta.add(
                "size_weighted", &bid, np, nc, sw_bytes, 24.0, 64.0 * npf + 80.0 * ncf, 0,
                "per particle: cell checks 4 + 4, radius 8, position 24, store 24, 16 per bucket (starts), \
                 32 per centre examined (index + centre), 24 per value gathered; per cell: field finiteness 24; \
                 counts from a sample (see notes)",
            );

            // Forces by cell value, then drag only: the cell-value + drag pipeline.
            let at0 = at_particles(&cl, &f);
            let mut u_p = vec![[0.0; 3]; np];
            let mut alpha_p = vec![0.0; np];
            let (mut total, mut drag, mut k, mut fe) = (
                vec![[0.0; 3]; np],
                vec![[0.0; 3]; np],
                vec![0.0; np],
                vec![[0.0; 3]; np],
            );
            let mut drag_model = [ForceModel::ErgunWenYuDrag(ErgunWenYu::default())];
            // One pipeline, timed for the particles in two orders below.
            let mut time_cell_value_drag = |c: &mut Criterion, group: &str, p: &ParticleView| {
                let mut g = c.benchmark_group(group);
                g.throughput(Throughput::Elements(np as u64));
                g.bench_function(BenchmarkId::from_parameter(&bid), |b| {
                    b.iter(|| {
                        cell_value_vector(p.cells, &f.u, &mut u_p).unwrap();
                        cell_value_scalar(p.cells, &f.alpha, &mut alpha_p).unwrap();
                        let at = FluidAtParticles {
                            velocity: &u_p,
                            fluid_fraction: &alpha_p,
                            pressure_gradient: &[],
                            fluid_acceleration: &[],
                        };
                        let mut out = ForceOutputs {
                            total: &mut total,
                            drag: &mut drag,
                            drag_coefficient: &mut k,
                            exchange_explicit: &mut fe,
                        };
                        compute_forces(&mut drag_model, &fluid, p, &at, 1e-4, &mut out).unwrap();
                    });
                });
                g.finish();
            };
            time_cell_value_drag(c, "cell_value_drag", &p);
            meta.add(
                "cell_value_drag", &bid, np, nc, 472.0, 0.0, 148.0 * npf + 32.0 * ncf, 0,
                "cell_value_vector(u) 80 + cell_value_scalar(alpha) 32 + compute_forces([ErgunWenYuDrag]) 360",
            );

            // The same two interpolations with the particles sorted by host cell (what a
            // per-step sort would buy: streaming instead of random access to the cell data).
            let sorted = cl.sorted_by_cell();
            let ps = sorted.view();
            let mut g = c.benchmark_group("size_weighted_sorted");
            g.throughput(Throughput::Elements(np as u64));
            g.bench_function(BenchmarkId::from_parameter(&bid), |b| {
                b.iter(|| {
                    SizeWeighted::interpolate_vector(&ps, &index, &f.u, &mut u).unwrap();
                    black_box(&u);
                });
            });
            g.finish();
            meta.add(
                "size_weighted_sorted",
                &bid,
                np,
                nc,
                sw_bytes,
                24.0,
                64.0 * npf + 80.0 * ncf,
                0,
                "as size_weighted, particles sorted by host cell",
            );
            time_cell_value_drag(c, "cell_value_drag_sorted", &ps);
            meta.add(
                "cell_value_drag_sorted",
                &bid,
                np,
                nc,
                472.0,
                0.0,
                148.0 * npf + 32.0 * ncf,
                0,
                "as cell_value_drag, particles sorted by host cell",
            );
            drop(sorted);

            // Exchange fields from a drag + virtual-mass force set.
            let mut models = [
                ForceModel::ErgunWenYuDrag(ErgunWenYu::default()),
                ForceModel::VirtualMass(VirtualMass::default()),
            ];
            let at = FluidAtParticles {
                velocity: &at0.u,
                fluid_fraction: &at0.alpha,
                pressure_gradient: &at0.grad_p,
                fluid_acceleration: &at0.dudt,
            };
            let mut out = ForceOutputs {
                total: &mut total,
                drag: &mut drag,
                drag_coefficient: &mut k,
                exchange_explicit: &mut fe,
            };
            compute_forces(&mut models, &fluid, &p, &at, 1e-4, &mut out).unwrap();
            let (mut ksl, mut us, mut ex) = (vec![0.0; nc], vec![[0.0; 3]; nc], vec![[0.0; 3]; nc]);
            let mut g = c.benchmark_group("exchange");
            g.throughput(Throughput::Elements(np as u64));
            g.bench_function(BenchmarkId::from_parameter(&bid), |b| {
                b.iter(|| {
                    black_box(
                        exchange_fields(&p, &view, &k, &fe, &mut ksl, &mut us, &mut ex).unwrap(),
                    )
                });
            });
            g.finish();
            meta.add(
                "exchange", &bid, np, nc, 208.0, 144.0, 64.0 * npf + 64.0 * ncf, 0,
                "per particle: check 4 + 8 + 24, accumulate 4 + 8 + 24 + 24 + scatter RMW 16 + 48 + 48; \
                 per cell: zero 8 + 24 + 24, finish: read Ksl and the explicit sum 8 + 24, write 8 + 24 + 24 \
                 (a cell with particles also reads V_c and Us, 8 + 24, not counted)",
            );
        }
    }
}

/// Per-particle kernels: the force models one at a time, all four together, the diagnostics.
fn particles_only(c: &mut Criterion, meta: &mut Meta) {
    let max = max_n();
    let nc = 100_000.min(max);
    let mesh = BoxMesh::cubic(dims_for(nc), H);
    let f = cell_fields(nc, 13);
    let fluid = FluidProperties::new(1000.0, 1e-6).unwrap();
    type ModelSet = (
        &'static str,
        fn() -> Vec<ForceModel>,
        f64,
        f64,
        &'static str,
    );
    let sets: [ModelSet; 5] = [
        ("force_drag", || vec![ForceModel::ErgunWenYuDrag(ErgunWenYu::default())], 360.0, 148.0,
         "compute_forces plumbing 180 (checks 68, zero 4 outputs 80, finiteness 32) + drag 180"),
        ("force_pressure_gradient", || vec![ForceModel::PressureGradient], 288.0, 172.0,
         "plumbing 180 + grad p check 24 + model 84"),
        ("force_archimedes", || vec![ForceModel::Archimedes { gravity: [0.0, 0.0, -9.81] }], 240.0, 148.0,
         "plumbing 180 + model 60"),
        ("force_virtual_mass", || vec![ForceModel::VirtualMass(VirtualMass::default())], 438.0, 197.0,
         "plumbing 180 + Du/Dt check 24 + model 181 + state commit 53"),
        ("forces_all", || vec![
            ForceModel::ErgunWenYuDrag(ErgunWenYu::default()),
            ForceModel::PressureGradient,
            ForceModel::Archimedes { gravity: [0.0, 0.0, -9.81] },
            ForceModel::VirtualMass(VirtualMass::default()),
        ], 786.0, 221.0,
         "plumbing 180 + checks 48 + drag 180 + pressure gradient 84 + Archimedes 60 + virtual mass 234"),
    ];
    for &np in PARTICLE_COUNTS.iter().filter(|&&n| n <= max) {
        let cl = cloud(&mesh, np);
        let p = cl.view();
        let at0 = at_particles(&cl, &f);
        let at = FluidAtParticles {
            velocity: &at0.u,
            fluid_fraction: &at0.alpha,
            pressure_gradient: &at0.grad_p,
            fluid_acceleration: &at0.dudt,
        };
        let (mut total, mut drag, mut k, mut fe) = (
            vec![[0.0; 3]; np],
            vec![[0.0; 3]; np],
            vec![0.0; np],
            vec![[0.0; 3]; np],
        );
        let bid = format!("np{}", label(np));
        for (group, make, bytes, ws, basis) in &sets {
            let mut models = make();
            let mut g = c.benchmark_group(*group);
            g.throughput(Throughput::Elements(np as u64));
            g.bench_function(BenchmarkId::from_parameter(&bid), |b| {
                b.iter(|| {
                    let mut out = ForceOutputs {
                        total: &mut total,
                        drag: &mut drag,
                        drag_coefficient: &mut k,
                        exchange_explicit: &mut fe,
                    };
                    compute_forces(&mut models, &fluid, &p, &at, 1e-4, &mut out).unwrap();
                });
            });
            g.finish();
            meta.add(group, &bid, np, 0, *bytes, 0.0, ws * np as f64, 0, basis);
        }

        let volumes: Vec<f64> = cl.radii.iter().map(|&r| sphere_volume(r)).collect();
        let rho_p = vec![2500.0; np];
        let selected: Vec<bool> = (0..np).map(|i| i % COARSE_EVERY == 0).collect();
        let mut g = c.benchmark_group("diagnostics_sigma");
        g.throughput(Throughput::Elements(np as u64));
        g.bench_function(BenchmarkId::from_parameter(&bid), |b| {
            b.iter(|| {
                black_box(
                    diagnostics::sigma(&total, &volumes, &rho_p, 1000.0, 9.81, &selected).unwrap(),
                )
            });
        });
        g.finish();
        meta.add(
            "diagnostics_sigma", &bid, np, 0, 41.0, 0.0, 41.0 * np as f64, 0,
            "per particle: selection flag 1, force 24, volume 8, density 8 (all counted, although only \
             the 10 % selected read the last three)",
        );
    }
}

/// Diffusion voidage: per form and `diffusionSteps`, and sweeps in N_c and N_p.
fn diffusion(c: &mut Criterion, meta: &mut Meta) {
    let max = max_n();
    let forms = [
        DiffusionForm::Paper,
        DiffusionForm::Conservative,
        DiffusionForm::PerClass,
    ];
    let mut cases: Vec<(DiffusionForm, usize, usize, usize)> = Vec::new();
    let (np0, nc0) = (10_000.min(max), 100_000.min(max));
    for form in forms {
        for steps in [1, 16, 64] {
            cases.push((form, steps, np0, nc0));
        }
        for &nc in CELL_COUNTS.iter().filter(|&&n| n <= max && n != nc0) {
            cases.push((form, 1, np0, nc));
        }
    }
    for &np in PARTICLE_COUNTS.iter().filter(|&&n| n <= max && n != np0) {
        cases.push((DiffusionForm::Paper, 1, np, nc0));
    }
    cases.sort_by_key(|&(_, _, np, nc)| (nc, np));
    let mut current: Option<(usize, BoxMesh)> = None;
    for (form, steps, np, nc) in cases {
        if current.as_ref().is_none_or(|(n, _)| *n != nc) {
            current = Some((nc, BoxMesh::cubic(dims_for(nc), H)));
        }
        let mesh = &current.as_ref().unwrap().1;
        let topo = mesh.topology();
        let cl = cloud(mesh, np);
        let p = cl.view();
        let mut alpha = vec![0.0; nc];
        let mut pa = vec![0.0; np];
        let mut model = DiffusionVoidage::new(ALPHA_MIN, BANDWIDTH, 0.2, steps, form).unwrap();
        model.compute(&p, &topo, &mut alpha, &mut pa).unwrap();
        let substeps = model.last_substeps();
        let group = format!("diffusion_{}_s{steps}", form.name());
        let bid = id(np, nc);
        let mut g = c.benchmark_group(&group);
        g.throughput(Throughput::Elements(nc as u64));
        g.bench_function(BenchmarkId::from_parameter(&bid), |b| {
            b.iter(|| black_box(model.compute(&p, &topo, &mut alpha, &mut pa).unwrap()));
        });
        g.finish();
        let faces_per_cell = mesh.n_faces() as f64 / nc as f64;
        let per_step = match form {
            DiffusionForm::Paper => 8.0 + 32.0 + faces_per_cell * 80.0,
            _ => 8.0 + 32.0 + faces_per_cell * 64.0,
        };
        meta.add(
            &group, &bid, np, nc, 0.0, per_step * substeps as f64,
            72.0 * np as f64 + (84.0 + 8.0 * faces_per_cell) * nc as f64,
            substeps,
            "sub-steps only (a lower bound: the PCM, coarse-particle and Gamma-region passes are not counted): \
             per cell per sub-step: zero rate 8, update 16 + 8 + 8; per face: owner/neighbour 8, conductance 8, \
             field 16 (+ Gamma 16 for paper), rate RMW 32",
        );
    }
}

/// The whole-mesh sweep gathered on an (i, j, k) grid against the face-by-face sweep of the
/// same mesh (two faces swapped, so that its face order is not the grid's): the accuracy
/// benchmark's dense scene, 31^3 cells, 5000 particles of d / h = 2 (all coarse), `paper` and
/// `conservative` (ids `grid`, `faces` and `grid_conservative`, `faces_conservative`), b = 1.5
/// (15 sub-steps), on the solver's own mesh (`compute_on`). Gamma is 1 in every cell of the
/// uniform box, so both grid cases take the uniform sweep (one conductance, ghost walls: the
/// face sweep's result to round-off, not to the bit). `grid_general` times the general grid
/// loop on the same scene: one cell's volume is 1e-12 larger, so the cells' dtau / V differ
/// and the uniform sweep does not apply (the same operator to 1e-12).
/// `grid_conservative_exchange` and `grid_general_exchange` time smoothExchange (Ksl and Ksl
/// Us, four components) after the voidage call of the case before them; `grid_conservative_rank`
/// and `grid_general_rank` the voidage call on the scene as one rank of a decomposed box (961
/// processor faces on the x = 31 plane, fixed values on their other side).
fn grid_sweep(c: &mut Criterion) {
    use coupling_core::voidage::{DiffusionMesh, ProcessorFaces, SerialHalo};
    let mesh = BoxMesh::cubic([31, 31, 31], H);
    let mut rng = SplitMix64::new(0x6121D);
    let cl = random_cloud(&mesh, 5000, COARSE, COARSE, 1, &mut rng);
    let p = cl.view();
    let (mut owner, mut neighbour) = (mesh.owner.clone(), mesh.neighbour.clone());
    owner.swap(0, 1);
    neighbour.swap(0, 1);
    let shuffled = coupling_core::MeshTopology::new(
        &owner,
        &neighbour,
        &mesh.coefficient,
        &mesh.volumes,
        &mesh.sizes,
    )
    .unwrap();
    let mut volumes = mesh.volumes.clone();
    let middle = volumes.len() / 2;
    volumes[middle] *= 1.0 + 1e-12;
    let unequal = coupling_core::MeshTopology::new(
        &mesh.owner,
        &mesh.neighbour,
        &mesh.coefficient,
        &volumes,
        &mesh.sizes,
    )
    .unwrap();
    let mut g = c.benchmark_group("grid_sweep");
    // PCM on the same scene, the reference of issue 3's cost ratio (the mesh checked once, as
    // in the solver).
    {
        let view = mesh.view();
        let pcm = CentreVoidage::new(0.01).unwrap();
        let mut alpha = vec![0.0; mesh.n_cells()];
        let mut pa = vec![0.0; cl.len()];
        g.bench_function(BenchmarkId::from_parameter("centre"), |b| {
            b.iter(|| black_box(pcm.compute(&p, &view, &mut alpha, &mut pa).unwrap()));
        });
    }
    // A bed: the first half of the particles moved into the lower half of the box (the same
    // solid fraction there, a freeboard above), so Gamma is 1 in the bed and its reach and
    // 0.001 above it, and the sub-steps take the general grid loop. `centre` on the same
    // particles is its reference.
    {
        let mut bed = Cloud::default();
        for i in 0..cl.len() / 2 {
            let [x, y, z] = cl.positions[i];
            let x = [x, y, 0.5 * z];
            bed.push(x, cl.velocities[i], cl.radii[i], mesh.locate(x));
        }
        let bed_view = bed.view();
        let view = mesh.view();
        let pcm = CentreVoidage::new(0.01).unwrap();
        let dmesh = DiffusionMesh::new(&mesh.topology(), &ProcessorFaces::default()).unwrap();
        let mut model =
            DiffusionVoidage::new(0.01, 1.5, 0.2, 1, DiffusionForm::Conservative).unwrap();
        let mut alpha = vec![0.0; mesh.n_cells()];
        let mut pa = vec![0.0; bed.len()];
        g.bench_function(BenchmarkId::from_parameter("bed_centre"), |b| {
            b.iter(|| black_box(pcm.compute(&bed_view, &view, &mut alpha, &mut pa).unwrap()));
        });
        g.bench_function(BenchmarkId::from_parameter("bed_conservative"), |b| {
            b.iter(|| {
                black_box(
                    model
                        .compute_on(&bed_view, &dmesh, &mut SerialHalo, &mut alpha, &mut pa)
                        .unwrap(),
                )
            });
        });
        // The bed as one rank of a decomposed box, as `grid_conservative_rank` below.
        let (cells, coefficient) = last_x_plane(&mesh);
        let processor = ProcessorFaces {
            cells: &cells,
            coefficient: &coefficient,
        };
        let rank = DiffusionMesh::new(&mesh.topology(), &processor).unwrap();
        let mut model =
            DiffusionVoidage::new(0.01, 1.5, 0.2, 1, DiffusionForm::Conservative).unwrap();
        g.bench_function(BenchmarkId::from_parameter("bed_conservative_rank"), |b| {
            b.iter(|| {
                black_box(
                    model
                        .compute_on(&bed_view, &rank, &mut FixedRemote, &mut alpha, &mut pa)
                        .unwrap(),
                )
            });
        });
    }
    // The dense scene moving as in a coupled run (every particle 0.05 h a step, a 40-step
    // cycle out and back, one call per step): what the static calls above do not see of the
    // work that follows the particles (Gamma, its reach, the conductances).
    {
        let frames = moving_frames(&mesh, &cl, 0.05 * H, 40, &mut rng);
        let views: Vec<_> = frames.iter().map(Cloud::view).collect();
        let serial = DiffusionMesh::new(&mesh.topology(), &ProcessorFaces::default()).unwrap();
        // The same frames on one rank of a decomposed box too (processor faces on the x = 31
        // plane, the other side's values fixed), as `grid_conservative_rank` below.
        let (cells, coefficient) = last_x_plane(&mesh);
        let processor = ProcessorFaces {
            cells: &cells,
            coefficient: &coefficient,
        };
        let rank = DiffusionMesh::new(&mesh.topology(), &processor).unwrap();
        let mut alpha = vec![0.0; mesh.n_cells()];
        let mut pa = vec![0.0; cl.len()];
        for (id, dmesh, halo) in [
            (
                "grid_conservative_moving",
                &serial,
                &mut SerialHalo as &mut dyn coupling_core::voidage::Halo,
            ),
            ("grid_conservative_moving_rank", &rank, &mut FixedRemote),
        ] {
            let mut model =
                DiffusionVoidage::new(0.01, 1.5, 0.2, 1, DiffusionForm::Conservative).unwrap();
            let mut t = 0;
            g.bench_function(BenchmarkId::from_parameter(id), |b| {
                b.iter(|| {
                    let p = &views[t % views.len()];
                    t += 1;
                    black_box(
                        model
                            .compute_on(p, dmesh, &mut *halo, &mut alpha, &mut pa)
                            .unwrap(),
                    )
                });
            });
        }
    }
    let cases = [
        ("grid", mesh.topology(), DiffusionForm::Paper),
        ("grid_general", unequal, DiffusionForm::Conservative),
        ("faces", shuffled, DiffusionForm::Paper),
        (
            "grid_conservative",
            mesh.topology(),
            DiffusionForm::Conservative,
        ),
        ("faces_conservative", shuffled, DiffusionForm::Conservative),
    ];
    for (id, topology, form) in cases {
        let dmesh = DiffusionMesh::new(&topology, &ProcessorFaces::default()).unwrap();
        assert_eq!(dmesh.grid_extents().is_some(), id.starts_with("grid"));
        let mut model = DiffusionVoidage::new(0.01, 1.5, 0.2, 1, form).unwrap();
        let mut alpha = vec![0.0; mesh.n_cells()];
        let mut pa = vec![0.0; cl.len()];
        g.bench_function(BenchmarkId::from_parameter(id), |b| {
            b.iter(|| {
                black_box(
                    model
                        .compute_on(&p, &dmesh, &mut SerialHalo, &mut alpha, &mut pa)
                        .unwrap(),
                )
            });
        });
        // The same scene as one rank of a decomposed box: processor faces on the x = 31 plane
        // (961, every cell of the last layer), the other side's values fixed (one rank, no MPI).
        if form == DiffusionForm::Conservative && id.starts_with("grid") {
            let (cells, coefficient) = last_x_plane(&mesh);
            let processor = ProcessorFaces {
                cells: &cells,
                coefficient: &coefficient,
            };
            let rank = DiffusionMesh::new(&topology, &processor).unwrap();
            let mut model = DiffusionVoidage::new(0.01, 1.5, 0.2, 1, form).unwrap();
            g.bench_function(BenchmarkId::from_parameter(format!("{id}_rank")), |b| {
                b.iter(|| {
                    black_box(
                        model
                            .compute_on(&p, &rank, &mut FixedRemote, &mut alpha, &mut pa)
                            .unwrap(),
                    )
                });
            });
        }
        // smoothExchange on the same scene: Ksl and Ksl Us (four components) through the
        // voidage's sub-steps, after the voidage call that sets them up (the fields are
        // smoothed again each iteration: the same work).
        if form == DiffusionForm::Conservative && id != "faces_conservative" {
            let n = mesh.n_cells();
            let mut ksl: Vec<f64> = (0..n)
                .map(|c| if c % 3 == 0 { 50.0 } else { 0.0 })
                .collect();
            let mut us = vec![[0.0, 0.0, 0.1]; n];
            // The voidage call first, so that the case also runs when a filter leaves the
            // voidage case out.
            model
                .compute_on(&p, &dmesh, &mut SerialHalo, &mut alpha, &mut pa)
                .unwrap();
            // The voidage and the exchange fields in turn, as in a coupling step: one and four
            // components through the same scratch.
            g.bench_function(BenchmarkId::from_parameter(format!("{id}_both")), |b| {
                b.iter(|| {
                    model
                        .compute_on(&p, &dmesh, &mut SerialHalo, &mut alpha, &mut pa)
                        .unwrap();
                    black_box(
                        model
                            .smooth_exchange_on(&dmesh, &mut SerialHalo, &mut ksl, &mut us)
                            .unwrap(),
                    )
                });
            });
            g.bench_function(BenchmarkId::from_parameter(format!("{id}_exchange")), |b| {
                b.iter(|| {
                    black_box(
                        model
                            .smooth_exchange_on(&dmesh, &mut SerialHalo, &mut ksl, &mut us)
                            .unwrap(),
                    )
                });
            });
        }
    }
    g.finish();
}

/// Processor faces on the x = 31 plane of the 31^3 grid_sweep box (961, every cell of its
/// last layer), with the coefficient of a cubic cell.
fn last_x_plane(mesh: &BoxMesh) -> (Vec<i32>, Vec<f64>) {
    let cells: Vec<i32> = (0..mesh.n_cells())
        .filter(|&c| c % 31 == 30)
        .map(|c| c as i32)
        .collect();
    let coefficient = vec![H; cells.len()];
    (cells, coefficient)
}

/// A one-rank stand-in for the other side of processor faces: fixed remote values, the rank's
/// own reductions.
struct FixedRemote;

impl coupling_core::voidage::Halo for FixedRemote {
    fn exchange(&mut self, _local: &[f64], remote: &mut [f64]) {
        remote.fill(0.3);
    }
    fn reduce_max(&mut self, x: f64) -> f64 {
        x
    }
    fn reduce_min(&mut self, x: f64) -> f64 {
        x
    }
    fn reduce_max_in_place(&mut self, _values: &mut [f64]) {}
}

/// A moving scene on a grid: Gamma's regions change at their edges from one call to the next,
/// as in a coupled run. 40^3 cells, 10 000 particles, every tenth coarse (d / h = 2), b = 1;
/// each iteration takes two calls, alternating between the cloud and the same cloud with every
/// twentieth coarse particle moved by one cell along x, so each call changes Gamma in a few
/// cells (the conductances updated around them, not rebuilt).
fn moving_regions(c: &mut Criterion) {
    use coupling_core::voidage::{DiffusionMesh, ProcessorFaces, SerialHalo};
    let mesh = BoxMesh::cubic([40, 40, 40], H);
    let mut rng = SplitMix64::new(0x40B1);
    let still = random_cloud(&mesh, 10_000, FINE, COARSE, COARSE_EVERY, &mut rng);
    let mut moved = still.clone();
    for i in (0..moved.len()).step_by(20 * COARSE_EVERY) {
        let x = &mut moved.positions[i];
        x[0] = (x[0] + H).rem_euclid(mesh.extent()[0]);
        moved.cells[i] = mesh.locate(*x);
    }
    let topology = mesh.topology();
    let dmesh = DiffusionMesh::new(&topology, &ProcessorFaces::default()).unwrap();
    assert!(dmesh.grid_extents().is_some());
    let mut g = c.benchmark_group("moving_regions");
    for form in [DiffusionForm::Paper, DiffusionForm::Conservative] {
        let mut model = DiffusionVoidage::new(ALPHA_MIN, BANDWIDTH, 0.2, 1, form).unwrap();
        let mut alpha = vec![0.0; mesh.n_cells()];
        let mut pa = vec![0.0; still.len()];
        let (a, b) = (still.view(), moved.view());
        g.bench_function(BenchmarkId::from_parameter(form.name()), |bencher| {
            bencher.iter(|| {
                for p in [&a, &b] {
                    black_box(
                        model
                            .compute_on(p, &dmesh, &mut SerialHalo, &mut alpha, &mut pa)
                            .unwrap(),
                    );
                }
            });
        });
    }
    g.finish();
}

/// `sizeWeighted` for coarse particles: the accuracy benchmark's dense scene (31^3 cells, 5000
/// particles of d / h = 2 in random order), U and grad p in one search per particle, as the
/// coupled solver calls it. Each sphere holds about four centres and its search spans 3^3
/// buckets, so this is the search's cost, where the kernel tables' fine particles mostly
/// take the host-cell shortcut.
fn coarse_size_weighted(c: &mut Criterion) {
    let mesh = BoxMesh::cubic([31, 31, 31], H);
    let mut rng = SplitMix64::new(0x5123);
    let cl = random_cloud(&mesh, 5000, COARSE, COARSE, 1, &mut rng);
    let p = cl.view();
    let index = CellCentreIndex::new(&mesh.centres).unwrap();
    let f = cell_fields(mesh.n_cells(), 0x5124);
    let (mut u, mut g) = (vec![[0.0; 3]; cl.len()], vec![[0.0; 3]; cl.len()]);
    let sorted = cl.sorted_by_cell();
    let ps = sorted.view();
    let mut group = c.benchmark_group("coarse_size_weighted");
    for (id, p) in [("random", &p), ("sorted", &ps)] {
        group.bench_function(BenchmarkId::from_parameter(id), |b| {
            b.iter(|| {
                SizeWeighted::interpolate_vectors(
                    p,
                    &index,
                    &[&f.u, &f.grad_p],
                    &mut [&mut u, &mut g],
                )
                .unwrap();
                black_box((&u, &g));
            });
        });
    }
    // A coupled run's steps: every particle moves 0.02, 0.05 or 0.2 h a step (40 frames, out
    // and back), one call per frame; the direct search (`*_direct`) against the candidates
    // kept between the calls.
    for travel in [0.02, 0.05, 0.2] {
        let frames = moving_frames(&mesh, &cl, travel * H, 40, &mut rng);
        let views: Vec<_> = frames.iter().map(Cloud::view).collect();
        let mut candidates = CandidateLists::new();
        for kept in [false, true] {
            let id = format!("moving_{travel}h_{}", if kept { "kept" } else { "direct" });
            let mut t = 0;
            group.bench_function(BenchmarkId::from_parameter(id), |b| {
                b.iter(|| {
                    let p = &views[t % views.len()];
                    t += 1;
                    let fields: &[&[[f64; 3]]] = &[&f.u, &f.grad_p];
                    let outs = &mut [&mut u[..], &mut g[..]];
                    if kept {
                        SizeWeighted::interpolate_vectors_with(
                            &mut candidates,
                            p,
                            &index,
                            fields,
                            outs,
                        )
                    } else {
                        SizeWeighted::interpolate_vectors(p, &index, fields, outs)
                    }
                    .unwrap();
                    black_box((&u, &g));
                });
            });
        }
    }
    // As in a coupling step: each search right after the diffusion voidage of the same scene
    // (not timed), which leaves the centres and the fields out of the L2 cache.
    use coupling_core::voidage::{DiffusionMesh, ProcessorFaces, SerialHalo};
    let topology = mesh.topology();
    let dmesh = DiffusionMesh::new(&topology, &ProcessorFaces::default()).unwrap();
    let mut voidage =
        DiffusionVoidage::new(0.01, 1.5, 0.2, 1, DiffusionForm::Conservative).unwrap();
    let (mut alpha, mut pa) = (vec![0.0; mesh.n_cells()], vec![0.0; cl.len()]);
    group.bench_function(BenchmarkId::from_parameter("after_voidage"), |b| {
        b.iter_batched(
            || {
                voidage
                    .compute_on(&p, &dmesh, &mut SerialHalo, &mut alpha, &mut pa)
                    .unwrap();
            },
            |()| {
                SizeWeighted::interpolate_vectors(
                    &p,
                    &index,
                    &[&f.u, &f.grad_p],
                    &mut [&mut u, &mut g],
                )
                .unwrap();
                black_box((&u, &g));
            },
            BatchSize::PerIteration,
        );
    });
    group.finish();
}

/// The per-mesh setup that the solver does once: the cell-centre index.
fn setup(c: &mut Criterion, meta: &mut Meta) {
    for &nc in CELL_COUNTS.iter().filter(|&&n| n <= max_n()) {
        let mesh = BoxMesh::cubic(dims_for(nc), H);
        let bid = format!("nc{}", label(nc));
        let mut g = c.benchmark_group("cell_centre_index_new");
        g.throughput(Throughput::Elements(nc as u64));
        g.bench_function(BenchmarkId::from_parameter(&bid), |b| {
            b.iter(|| black_box(CellCentreIndex::new(&mesh.centres).unwrap()));
        });
        g.finish();
        meta.add(
            "cell_centre_index_new",
            &bid,
            0,
            nc,
            0.0,
            24.0 * 6.0 + 16.0,
            48.0 * nc as f64,
            0,
            "per cell: bounds 24, two bucket passes 48, copy 48, starts and cells 16 (approximate)",
        );
    }
}

/// Stream-like kernels (McCalpin's STREAM convention: copy counts 16 B per element, triad 24 B;
/// write-allocate traffic is not counted). One thread (the bound for the single-threaded kernels
/// above) and two threads (the machine).
fn stream(c: &mut Criterion, meta: &mut Meta) {
    let n = stream_n();
    let a: Vec<f64> = (0..n).map(|i| (i % 7) as f64).collect();
    let bv: Vec<f64> = (0..n).map(|i| (i % 5) as f64).collect();
    let mut out = vec![0.0_f64; n];
    let s = 3.0;
    let bid = format!("n{}", label(n));
    let mut g = c.benchmark_group("stream");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(4));
    g.throughput(Throughput::Bytes(16 * n as u64));
    g.bench_function(BenchmarkId::new("copy_1t", &bid), |b| {
        b.iter(|| {
            out.copy_from_slice(&a);
            black_box(&out);
        });
    });
    g.throughput(Throughput::Bytes(24 * n as u64));
    g.bench_function(BenchmarkId::new("triad_1t", &bid), |b| {
        b.iter(|| {
            for ((o, x), y) in out.iter_mut().zip(&a).zip(&bv) {
                *o = x + s * y;
            }
            black_box(&out);
        });
    });
    g.bench_function(BenchmarkId::new("triad_2t", &bid), |b| {
        b.iter(|| {
            let half = n / 2;
            let (o1, o2) = out.split_at_mut(half);
            let (a1, a2) = a.split_at(half);
            let (b1, b2) = bv.split_at(half);
            std::thread::scope(|sc| {
                sc.spawn(|| {
                    for ((o, x), y) in o1.iter_mut().zip(a1).zip(b1) {
                        *o = x + s * y;
                    }
                });
                for ((o, x), y) in o2.iter_mut().zip(a2).zip(b2) {
                    *o = x + s * y;
                }
            });
            black_box(&out);
        });
    });
    g.finish();
    for (kind, bytes) in [("copy_1t", 16.0), ("triad_1t", 24.0), ("triad_2t", 24.0)] {
        meta.add(
            "stream",
            &format!("{kind}/{bid}"),
            0,
            n,
            0.0,
            bytes,
            24.0 * n as f64,
            0,
            "STREAM convention: copy 16 B, triad 24 B per element (write-allocate not counted)",
        );
    }
}

fn main() {
    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(if quick() { 100 } else { 500 }))
        .measurement_time(Duration::from_millis(if quick() { 300 } else { 2000 }))
        .nresamples(10_000)
        .without_plots()
        .configure_from_args();
    let mut meta = Meta::default();
    meta.notes.push(("load_start".into(), loadavg()));
    meta.notes.push(("cpu".into(), cpu_model()));
    meta.notes.push(("src_hash".into(), src_hash()));
    meta.notes.push((
        "cores".into(),
        std::thread::available_parallelism()
            .map_or(0, |n| n.get())
            .to_string(),
    ));
    meta.notes.push(("max_n".into(), max_n().to_string()));
    meta.notes.push(("quick".into(), quick().to_string()));
    meta.notes.push((
        "args".into(),
        std::env::args().skip(1).collect::<Vec<_>>().join(" "),
    ));
    meta.notes.push((
        "started_unix".into(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs())
            .to_string(),
    ));
    stream(&mut c, &mut meta);
    grid(&mut c, &mut meta);
    particles_only(&mut c, &mut meta);
    diffusion(&mut c, &mut meta);
    grid_sweep(&mut c);
    moving_regions(&mut c);
    coarse_size_weighted(&mut c);
    setup(&mut c, &mut meta);
    c.final_summary();
}
