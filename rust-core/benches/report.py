#!/usr/bin/python3
"""Writes the kernel-benchmark section of docs/performance.md from a criterion run of
`cargo bench -p coupling-core --bench kernels`.

Reads, for every benchmark folder target/criterion/<group>/<id>/, criterion's
new/estimates.json (median time per call) and the bench's kernels-meta.json (N_p, N_c, the
bytes-moved model, sub-steps, load average). Replaces the text between the markers
<!-- kernel-bench:begin --> and <!-- kernel-bench:end --> (appends them if missing).

Usage (from the repository root):
    /usr/bin/python3 rust-core/benches/report.py [--target target] [--doc docs/performance.md]
"""

import argparse
import glob
import json
import math
import os
import sys

BEGIN = "<!-- kernel-bench:begin -->"
END = "<!-- kernel-bench:end -->"
COMMAND = "cargo bench -p coupling-core --bench kernels"

GRID = ["pcm", "divided", "cell_value", "size_weighted", "size_weighted_sorted",
        "cell_value_drag", "cell_value_drag_sorted", "exchange"]
FORCES = ["force_drag", "force_pressure_gradient", "force_archimedes", "force_virtual_mass",
          "forces_all", "diagnostics_sigma"]
TITLES = {
    "pcm": "`centre` (PCM) voidage",
    "divided": "`divided` voidage (29 satellites)",
    "cell_value": "`cellValue` interpolation (vector)",
    "size_weighted": "`sizeWeighted` interpolation (vector)",
    "cell_value_drag": "cellValue(U, alpha) + ErgunWenYuDrag",
    "size_weighted_sorted": "`sizeWeighted`, particles sorted by host cell",
    "cell_value_drag_sorted": "cellValue(U, alpha) + ErgunWenYuDrag, particles sorted by host cell",
    "exchange": "`exchange_fields` (implicit)",
    "force_drag": "`ErgunWenYuDrag` (compute_forces)",
    "force_pressure_gradient": "`pressureGradient` (compute_forces)",
    "force_archimedes": "`Archimedes` (compute_forces)",
    "force_virtual_mass": "`virtualMass` (compute_forces)",
    "forces_all": "all four forces (compute_forces)",
    "diagnostics_sigma": "`diagnostics::sigma`",
}


def caches():
    """L2 / L3 sizes from lscpu (the report is generated on the benchmark machine)."""
    try:
        import subprocess
        text = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
    except OSError:
        return ""
    found = []
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if key.strip() in ("L1d cache", "L2 cache", "L3 cache"):
            found.append(f"{key.strip()} {value.strip()}")
    return "; ".join(found)


def load(criterion_dir):
    rows = []
    for meta_path in glob.glob(os.path.join(criterion_dir, "**", "kernels-meta.json"),
                               recursive=True):
        folder = os.path.dirname(meta_path)
        est = os.path.join(folder, "new", "estimates.json")
        if not os.path.exists(est):
            continue
        with open(meta_path) as f:
            meta = json.load(f)
        with open(est) as f:
            e = json.load(f)
        meta["t"] = e["median"]["point_estimate"] * 1e-9  # s per call
        ci = e["mean"]["confidence_interval"]
        meta["ci"] = (ci["upper_bound"] - ci["lower_bound"]) * 0.5e-9 / meta["t"]
        meta["mtime"] = os.path.getmtime(est)
        rows.append(meta)
    return rows


def si(x, unit=""):
    if x == 0 or not math.isfinite(x):
        return f"{x:g}{unit}"
    for scale, prefix in [(1e9, "G"), (1e6, "M"), (1e3, "k"), (1, ""), (1e-3, "m"), (1e-6, "µ"),
                          (1e-9, "n")]:
        if abs(x) >= scale:
            return f"{x / scale:.3g} {prefix}{unit}"
    return f"{x:.3g} {unit}"


def lab(n):
    """1000 -> 1e3."""
    if n <= 0:
        return str(n)
    e = math.log10(n)
    return f"1e{round(e)}" if abs(e - round(e)) < 1e-9 else f"{n:g}"


def fit_exponent(points):
    """Least-squares slope of log t against log N."""
    pts = [(math.log(n), math.log(t)) for n, t in points if n > 0 and t > 0]
    if len(pts) < 2:
        return None
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    sxy = sum((p[0] - mx) * (p[1] - my) for p in pts)
    return sxy / sxx if sxx > 0 else None


def fmt_exp(x):
    return "-" if x is None else f"{x:.2f}"


def compare(rows, other_rows):
    """Run-to-run spread against an earlier run of the same benchmarks."""
    old = {(r["group"], r["id"]): r["t"] for r in other_rows}
    ratios = sorted(r["t"] / old[(r["group"], r["id"])] for r in rows
                    if (r["group"], r["id"]) in old)
    if not ratios:
        return ""
    dev = sorted(abs(x - 1) for x in ratios)
    med = dev[len(dev) // 2]
    p90 = dev[min(len(dev) - 1, int(0.9 * len(dev)))]
    return (f"Against an earlier full run of the same command (same day, under the same kind of load; "
            f"`report.py --compare <copy of that run's target/criterion>`), the "
            f"{len(ratios)} medians differ by {med * 100:.0f} % (median) and {p90 * 100:.0f} % "
            f"(90th percentile); ratios new/old from {ratios[0]:.2f} to {ratios[-1]:.2f}.")


def build(rows, doc_rel_target, spread=""):
    by = {}
    for r in rows:
        by.setdefault(r["group"], []).append(r)
    notes = rows[0] if rows else {}
    stream = {r["id"].split("/")[0]: r for r in by.get("stream", [])}
    bw1 = None
    lines = []
    out = lines.append

    out("## Kernel benchmarks (rust-core)")
    out("")
    out(f"Made by `{COMMAND}` (criterion, `rust-core/benches/kernels.rs`), from the repository "
        f"root, then `/usr/bin/python3 rust-core/benches/report.py` for these tables. Every number "
        f"below comes from that run; none from a timed test. Smaller runs: "
        f"`COUPLING_BENCH_MAX_N=100000 {COMMAND}` (N <= 1e5) or `COUPLING_BENCH_QUICK=1 {COMMAND}` "
        f"(N <= 1e4, short sampling); one group: `{COMMAND} -- pcm`.")
    out("")
    loads = sorted({r.get("load_after", "").split(" ")[0] for r in rows if r.get("load_after")},
                   key=lambda s: float(s) if s else 0)
    start = notes.get("load_start", "?").split(" ")[0]
    busiest = max([float(x) for x in loads + [start] if x not in ("", "?")] or [0.0])
    load = (f"the 1-minute load average was {start} at the start and between "
            f"{loads[0] if loads else '?'} and {loads[-1] if loads else '?'} after individual "
            f"benchmarks")
    if busiest < 1.5:
        load = (f"the host was otherwise idle ({load}: the bench's own thread and little else), "
                f"though its speed drifts by tens of percent between runs; treat small "
                f"differences as noise.")
    else:
        load = (f"the machine has only 2 cores and other work was running during the run "
                f"({load}), so a kernel may have shared its core; expect a few 10 % of noise and "
                f"treat small differences as noise.")
    sources = {r.get("src_hash", "?") for r in rows}
    edited = (" (the source tree changed between them; re-run for the current code)"
              if len(sources) > 1 else "")
    out(f"**Machine and conditions.** {notes.get('cpu', '?')}, {notes.get('cores', '?')} cores, "
        f"24 GiB ({caches()}); every kernel runs on one thread; {load} Sampling: 10 samples, "
        f"0.5 s warm-up, 2 s measurement per benchmark; the time is criterion's median per call "
        f"(the `±` column is the half-width of the 95 % interval of the mean, relative). The "
        f"`rust-core/src` hash of each invocation is listed below{edited}. Max N "
        f"{notes.get('max_n', '?')}. {spread}")
    out("")
    runs = {}
    for r in rows:
        runs.setdefault((r.get("args", ""), r.get("src_hash", "?")), set()).add(r["group"])
    out("Invocations that made the numbers (criterion keeps the latest result of each "
        "benchmark):")
    out("")
    for (args, src), groups in sorted(runs.items(), key=lambda kv: -len(kv[1])):
        extra = " ".join(a for a in args.split() if a != "--bench")
        cmd = COMMAND + (f" -- {extra}" if extra else "")
        out(f"- `{cmd}` (src `{src}`): {', '.join(sorted(groups))}")
    out("")

    # Stream
    out("### Memory bandwidth (stream-like kernels, same run)")
    out("")
    out("| kernel | N (doubles) | time | bandwidth | ± |")
    out("|---|---|---|---|---|")
    for kind in ["copy_1t", "triad_1t", "triad_2t"]:
        r = stream.get(kind)
        if not r:
            continue
        bw = r["bytes_per_cell"] * r["nc"] / r["t"]
        if kind == "triad_1t":
            bw1 = bw
        out(f"| {kind.replace('_1t', ', 1 thread').replace('_2t', ', 2 threads')} | "
            f"{lab(r['nc'])} | {si(r['t'], 's')} | {si(bw, 'B/s')} | {r['ci'] * 100:.1f} % |")
    out("")
    out("STREAM convention: copy counts 16 B and triad (a = b + s c) 24 B per element; the "
        "write-allocate read of the destination is not counted (for triad the DRAM traffic is 4/3 "
        "of it; the copy, `copy_from_slice`, may use non-temporal stores that avoid it). "
        "The kernels below are single-threaded, so their bound is the **1-thread triad** "
        f"bandwidth, {si(bw1 or float('nan'), 'B/s')}: the `% bw` columns are the kernel's modelled "
        "bytes per second divided by it. A `% bw` above 100 means the data came from cache, not "
        "DRAM: the fraction is meaningful for working sets well above the L2 cache (N = 1e6).")
    out("")

    out("### Bytes-moved model")
    out("")
    out("Bytes per call = B_p N_p + B_c N_c, counted from the data layout of the code's passes "
        "(structure of arrays: positions, velocities and per-cell vectors 24 B per entry, "
        "scalars 8 B, host cells 4 B): every pass over an array counts again (no cache reuse "
        "between passes assumed), a random gather or scatter counts 8 B per double (not the "
        "64-B cache line it may really cost), stores count once. The particles are in random "
        "order with respect to their cells, so the gathers and scatters are random accesses: "
        "with N_c = 1e4 the cell arrays stay in cache, with 1e6 they do not. Working set: the "
        "distinct arrays a call touches (inputs, outputs, model state; the library allocates "
        "nothing per step, see `rust-core/tests/allocations.rs`).")
    out("")
    out("| kernel | B_p (B/particle) | B_c (B/cell) | basis |")
    out("|---|---|---|---|")
    seen = set()
    for g in GRID + FORCES:
        for r in by.get(g, []):
            if g in seen:
                break
            seen.add(g)
            out(f"| {TITLES.get(g, g)} | {r['bytes_per_particle']:.0f} | "
                f"{r['bytes_per_cell']:.0f} | {r['basis']} |")
    sw = [r for r in by.get("size_weighted", [])]
    if sw:
        ex = sorted(sw, key=lambda r: (r["nc"], r["np"]))[-1]
        out(f"| (sizeWeighted B_p varies with the search: {min(r['bytes_per_particle'] for r in sw):.0f}"
            f"-{max(r['bytes_per_particle'] for r in sw):.0f} B) | | | |")
    diff_groups = sorted(g for g in by if g.startswith("diffusion_"))
    if diff_groups:
        r = by[diff_groups[0]][0]
        out(f"| diffusion, per sub-step | 0 | see table | {r['basis']} |")
    out("")

    def grid_table(g):
        rs = sorted(by.get(g, []), key=lambda r: (r["nc"], r["np"]))
        if not rs:
            return
        out(f"#### {TITLES.get(g, g)}")
        out("")
        out("| N_p | N_c | time/call | particles/s | cells/s | bytes/particle (all, B/N_p) | "
            "% bw | working set | ± |")
        out("|---|---|---|---|---|---|---|---|---|")
        for r in rs:
            total = r["bytes_per_particle"] * r["np"] + r["bytes_per_cell"] * r["nc"]
            pct = 100 * total / r["t"] / bw1 if bw1 else float("nan")
            out(f"| {lab(r['np'])} | {lab(r['nc'])} | {si(r['t'], 's')} | {si(r['np'] / r['t'])} | "
                f"{si(r['nc'] / r['t'])} | {total / r['np']:.0f} | {pct:.0f} | "
                f"{si(r['working_set'], 'B')} | {r['ci'] * 100:.0f} % |")
        out("")

    out("### Per-particle and per-cell kernels (N_p x N_c grid)")
    out("")
    for g in GRID:
        grid_table(g)

    out("### Force models and diagnostics (per particle; inputs by cell value on a 1e5-cell mesh)")
    out("")
    out("| kernel | N_p | time/call | particles/s | B/particle | % bw | ± |")
    out("|---|---|---|---|---|---|---|")
    for g in FORCES:
        for r in sorted(by.get(g, []), key=lambda r: r["np"]):
            pct = 100 * r["bytes_per_particle"] * r["np"] / r["t"] / bw1 if bw1 else float("nan")
            out(f"| {TITLES.get(g, g)} | {lab(r['np'])} | {si(r['t'], 's')} | "
                f"{si(r['np'] / r['t'])} | {r['bytes_per_particle']:.0f} | {pct:.0f} | "
                f"{r['ci'] * 100:.0f} % |")
    out("")

    out("### Diffusion voidage (bandwidth 1, threshold 0.2, alphaMin 0.3; 10 % of the particles "
        "coarse at d/h = 2)")
    out("")
    out("`s<k>` is `diffusionSteps` (the minimum); the stability limit needs 7 sub-steps for "
        "b = d = 2h, so `s1` takes 7. `% bw` counts only the sub-step sweeps (a lower bound).")
    out("")
    out("| form | diffusionSteps | N_p | N_c | sub-steps | time/call | cells/s | cell sub-steps/s | "
        "% bw (sub-steps) | ± |")
    out("|---|---|---|---|---|---|---|---|---|---|")
    for g in diff_groups:
        form, steps = g[len("diffusion_"):].rsplit("_s", 1)
        for r in sorted(by[g], key=lambda r: (r["nc"], r["np"])):
            pct = 100 * r["bytes_per_cell"] * r["nc"] / r["t"] / bw1 if bw1 else float("nan")
            out(f"| {form} | {steps} | {lab(r['np'])} | {lab(r['nc'])} | {r['substeps']} | "
                f"{si(r['t'], 's')} | {si(r['nc'] / r['t'])} | "
                f"{si(r['nc'] * r['substeps'] / r['t'])} | {pct:.0f} | {r['ci'] * 100:.0f} % |")
    out("")
    idx = sorted(by.get("cell_centre_index_new", []), key=lambda r: r["nc"])
    if idx:
        out("Once per static mesh, `CellCentreIndex::new`: " + ", ".join(
            f"{si(r['t'], 's')} at N_c = {lab(r['nc'])}" for r in idx) + ".")
        out("")

    findings(by, bw1, out)

    # Scaling exponents
    out("### Scaling (least-squares slope of log time against log N)")
    out("")
    out("An exponent of 1 is linear growth. *Diagonal*: N_p = N_c = 1e4, 1e5, 1e6 together (and 1e5, 1e6 only, both out of "
        "the L2 cache). "
        "*N_p sweep*: N_p = 1e4 ... 1e6 at N_c = 1e4 (the per-particle work dominates). *N_c "
        "sweep*: N_c = 1e4 ... 1e6 at N_p = 1e3 (the per-cell work dominates). *Linear model*: "
        "t = a N_p + b N_c + c fitted to the whole 12-point grid (relative residuals), with its "
        "largest relative misfit; a small misfit means the cost is linear in N_p and N_c "
        "jointly. Exponents above 1 come from the cache: small cases run from L1/L2, 1e6 "
        "entries from DRAM (random gathers/scatters, since particles are not sorted by cell).")
    out("")
    out("| kernel | diagonal 1e4-1e6 | diagonal 1e5-1e6 | N_p sweep | N_c sweep | "
        "a (ns/particle) | b (ns/cell) | largest misfit |")
    out("|---|---|---|---|---|---|---|---|")
    for g in GRID:
        rs = by.get(g, [])
        if not rs:
            continue
        diag = fit_exponent([(r["np"], r["t"]) for r in rs if r["np"] == r["nc"]])
        diag_hi = fit_exponent([(r["np"], r["t"]) for r in rs
                                if r["np"] == r["nc"] and r["np"] >= 100_000])
        sp = fit_exponent([(r["np"], r["t"]) for r in rs
                           if r["nc"] == 10_000 and r["np"] >= 10_000])
        sc = fit_exponent([(r["nc"], r["t"]) for r in rs if r["np"] == 1_000])
        a, b, misfit = linear_fit(rs)
        out(f"| {TITLES.get(g, g)} | {fmt_exp(diag)} | {fmt_exp(diag_hi)} | {fmt_exp(sp)} | "
            f"{fmt_exp(sc)} | "
            f"{a} | {b} | {misfit} |")
    for g in FORCES:
        rs = by.get(g, [])
        if rs:
            e = fit_exponent([(r["np"], r["t"]) for r in rs if r["np"] >= 10_000])
            out(f"| {TITLES.get(g, g)} | - | - | {fmt_exp(e)} | - | "
                f"{min(r['t'] / r['np'] for r in rs) * 1e9:.1f}-"
                f"{max(r['t'] / r['np'] for r in rs) * 1e9:.1f} | - | - |")
    for g in diff_groups:
        rs = by[g]
        e_c = fit_exponent([(r["nc"], r["t"]) for r in rs if r["np"] == 10_000])
        e_p = fit_exponent([(r["np"], r["t"]) for r in rs if r["nc"] == 100_000])
        if e_c is None and e_p is None:
            continue
        ns = [r["t"] / (r["nc"] * max(r["substeps"], 1)) * 1e9 for r in rs]
        out(f"| {g} | - | - | {fmt_exp(e_p)} (N_p 1e3-1e6, N_c = 1e5) | "
            f"{fmt_exp(e_c)} (N_p = 1e4) | - | "
            f"{min(ns):.1f}-{max(ns):.1f} per cell and sub-step | - |")
    out("")
    return "\n".join(lines)


def findings(by, bw1, out):
    """Key comparisons, computed from the same data."""
    def get(g, np_, nc):
        for r in by.get(g, []):
            if r["np"] == np_ and r["nc"] == nc:
                return r
        return None

    def pct(r):
        if not r or not bw1:
            return "-"
        return f"{100 * (r['bytes_per_particle'] * r['np'] + r['bytes_per_cell'] * r['nc']) / r['t'] / bw1:.0f} %"

    def ratio(a, b):
        return f"{a['t'] / b['t']:.1f}x" if a and b else "-"

    M = 1_000_000
    pcm, pcm4 = get("pcm", M, M), get("pcm", M, 10_000)
    cvd, cvd4 = get("cell_value_drag", M, M), get("cell_value_drag", M, 10_000)
    cvds = get("cell_value_drag_sorted", M, M)
    sw, sws = get("size_weighted", M, M), get("size_weighted_sorted", M, M)
    sw5, sws5 = get("size_weighted", 100_000, 100_000), get("size_weighted_sorted", 100_000, 100_000)
    cv, cv5 = get("cell_value", M, M), get("cell_value", 100_000, 100_000)
    dp = get("diffusion_paper_s1", 10_000, 100_000)
    p45 = get("pcm", 10_000, 100_000)
    div = get("divided", 10_000, 100_000)
    out("### Findings (computed from the tables above)")
    out("")
    if pcm and cvd:
        out(f"- **Bandwidth criterion of issue 5** (PCM and cell-value interpolation with drag at "
            f">= 30 % of the measured bound at 1e6 particles), with the bytes model above: PCM "
            f"{pct(pcm)} at N_p = N_c = 1e6 ({pct(pcm4)} at N_c = 1e4); cellValue(U, alpha) + drag "
            f"{pct(cvd)} ({pct(cvd4)} at N_c = 1e4; {pct(cvds)} with the particles sorted by "
            f"cell). The bound itself was measured under the same load, and the model counts "
            f"8 B per random access where the hardware moves a 64-B line, so these fractions are "
            f"indicative, not a pass/fail measurement.")
    if sw and sws:
        out(f"- **Random access, not bandwidth, limits the gathers at 1e6 entries.** The particles "
            f"are in random order with respect to the cells (as LIGGGHTS' tag order is after "
            f"mixing). cellValue costs {cv5['t'] / cv5['np'] * 1e9:.0f} ns per particle at "
            f"1e5/1e5 and {cv['t'] / cv['np'] * 1e9:.0f} ns at 1e6/1e6; sizeWeighted, whose search "
            f"is a chain of dependent loads (bucket start, cell list, centre, value), "
            f"{sw['t'] / sw['np'] * 1e9:.0f} ns at 1e6/1e6 against "
            f"{sws['t'] / sws['np'] * 1e9:.0f} ns with the particles sorted by host cell "
            f"({ratio(sw, sws)} faster sorted; {ratio(sw5, sws5)} at 1e5/1e5). `CellCentreIndex` "
            f"stores the centres in bucket order and starts each search from the host cell; "
            f"sorting the particles by host cell once per coupling step was tried in the coupled "
            f"solver and dropped (the scattered writes of the partial sums cost more than it "
            f"saved, whole-case section).")
    if dp and p45:
        out(f"- **Diffusion** costs {ratio(dp, p45)} PCM at N_p = 1e4, N_c = 1e5 (bandwidth 1, "
            f"7 sub-steps over the whole mesh: the bench calls `compute` on a plain topology); its "
            f"cost follows N_c and the sub-step count, hardly N_p (exponent in the table below). "
            f"On the solver's own mesh (`compute_on`), when the particles are few, the sub-steps "
            f"visit only the cells within their reach (the narrow band, whole-case section), so "
            f"the cost follows the particles instead.")
    if div and p45:
        out(f"- **divided** costs {ratio(div, p45)} PCM at N_p = 1e4, N_c = 1e5 (29 scattered "
            f"shares per particle; the location of the satellite points by the caller is not "
            f"included).")
    out("")


def linear_fit(rs):
    """t = a np + b nc + c by least squares on relative residuals; returns formatted a, b and
    the largest relative misfit."""
    if len(rs) < 4:
        return "-", "-", "-"
    X = [(r["np"], r["nc"], 1.0) for r in rs]
    y = [r["t"] for r in rs]
    w = [1.0 / t for t in y]
    A = [[sum(wi * wi * xi[a] * xi[b] for xi, wi in zip(X, w)) for b in range(3)]
         for a in range(3)]
    v = [sum(wi * wi * xi[a] * yi for xi, yi, wi in zip(X, y, w)) for a in range(3)]
    try:
        sol = solve3(A, v)
    except ZeroDivisionError:
        return "-", "-", "-"
    misfit = max(abs(sol[0] * x[0] + sol[1] * x[1] + sol[2] - t) / t for x, t in zip(X, y))
    return f"{sol[0] * 1e9:.2f}", f"{sol[1] * 1e9:.2f}", f"{misfit * 100:.0f} %"


def solve3(A, v):
    M = [row[:] + [v[i]] for i, row in enumerate(A)]
    for c in range(3):
        p = max(range(c, 3), key=lambda r: abs(M[r][c]))
        M[c], M[p] = M[p], M[c]
        if M[c][c] == 0:
            raise ZeroDivisionError
        for r in range(3):
            if r != c:
                f = M[r][c] / M[c][c]
                M[r] = [a - f * b for a, b in zip(M[r], M[c])]
    return [M[i][3] / M[i][i] for i in range(3)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--target", default="target")
    ap.add_argument("--doc", default=os.path.join("docs", "performance.md"))
    ap.add_argument("--print", action="store_true", help="print the section, do not write")
    ap.add_argument("--compare", help="criterion folder of an earlier run (run-to-run spread)")
    args = ap.parse_args()
    rows = load(os.path.join(args.target, "criterion"))
    if not rows:
        sys.exit(f"no benchmark results under {args.target}/criterion: run `{COMMAND}` first")
    spread = ""
    if args.compare:
        other = load(args.compare)
        spread = compare(rows, other)
    section = BEGIN + "\n" + build(rows, args.target, spread) + "\n" + END
    if args.print:
        print(section)
        return
    text = ""
    if os.path.exists(args.doc):
        with open(args.doc) as f:
            text = f.read()
    if BEGIN in text and END in text:
        pre, rest = text.split(BEGIN, 1)
        post = rest.split(END, 1)[1]
        text = pre + section + post
    else:
        if not text:
            text = "# Performance\n\n"
        text = text.rstrip("\n") + "\n\n" + section + "\n"
    os.makedirs(os.path.dirname(args.doc) or ".", exist_ok=True)
    with open(args.doc, "w") as f:
        f.write(text)
    print(f"wrote {len(rows)} benchmarks into {args.doc}")


if __name__ == "__main__":
    main()
