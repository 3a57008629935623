//! Deterministic pseudo-random driver of `coupling_fuzz::run_case` for a stable toolchain (no
//! libFuzzer): random inputs of random length plus byte-level mutations of earlier inputs,
//! each run under `catch_unwind`; a panicking input is written to `fuzz/artifacts/driver/`.
//!
//! ```sh
//! cargo run --release --manifest-path fuzz/Cargo.toml --bin fuzz_driver -- --seconds 600 [--seed 1]
//! cargo run --release --manifest-path fuzz/Cargo.toml --bin fuzz_driver -- --replay FILE
//! ```

use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    if let Some(file) = value("--replay") {
        let data = std::fs::read(&file).expect("read the input");
        println!("{:?}", coupling_fuzz::run_case(&data));
        return;
    }
    let seconds: u64 = value("--seconds")
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let seed: u64 = value("--seed").and_then(|s| s.parse().ok()).unwrap_or(1);
    let mut rng = SplitMix64(seed);
    let deadline = Instant::now() + Duration::from_secs(seconds);
    let artifacts = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("artifacts/driver");
    std::panic::set_hook(Box::new(|_| {})); // counted below; the input is saved
    let mut pool: Vec<Vec<u8>> = Vec::new();
    let (mut execs, mut crashes, mut wild, mut completed) = (0u64, 0u64, 0u64, 0u64);
    let mut errors: BTreeMap<&'static str, u64> = BTreeMap::new();
    let mut slowest = Duration::ZERO;
    while Instant::now() < deadline {
        for _ in 0..64 {
            let data = if !pool.is_empty() && rng.below(2) == 0 {
                let mut d = pool[rng.below(pool.len())].clone();
                for _ in 0..1 + rng.below(8) {
                    match rng.below(3) {
                        0 if !d.is_empty() => {
                            let i = rng.below(d.len());
                            d[i] = rng.next() as u8;
                        }
                        1 => d.push(rng.next() as u8),
                        _ if !d.is_empty() => {
                            let i = rng.below(d.len());
                            d[i] ^= 1 << rng.below(8);
                        }
                        _ => {}
                    }
                }
                d
            } else {
                let max = [64, 512, 2048][rng.below(3)];
                let len = rng.below(1 + max);
                (0..len).map(|_| rng.next() as u8).collect()
            };
            let t0 = Instant::now();
            let result = catch_unwind(AssertUnwindSafe(|| coupling_fuzz::run_case(&data)));
            slowest = slowest.max(t0.elapsed());
            execs += 1;
            match result {
                Ok(o) => {
                    wild += u64::from(o.wild);
                    completed += u64::from(o.completed);
                    if let Some(e) = o.error {
                        *errors.entry(e).or_default() += 1;
                    }
                    if pool.len() < 4096 && rng.below(16) == 0 {
                        pool.push(data);
                    }
                }
                Err(_) => {
                    crashes += 1;
                    let _ = std::fs::create_dir_all(&artifacts);
                    let path = artifacts.join(format!("crash-{seed}-{execs}.bin"));
                    let _ = std::fs::write(&path, &data);
                    eprintln!("crash #{crashes} at exec {execs}: {}", path.display());
                }
            }
        }
    }
    println!(
        "fuzz_driver: seed {seed}, {seconds} s, {execs} executions, {crashes} crashes, \
         {wild} wild inputs, {completed} complete steps, slowest input {:.1} ms",
        slowest.as_secs_f64() * 1e3
    );
    println!("errors returned (expected for wild inputs): {errors:?}");
    if crashes > 0 {
        std::process::exit(1);
    }
}
