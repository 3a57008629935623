#!/usr/bin/python3
"""Post-processing of one binary-segregation run: summary.json and the run's own figures.

    /usr/bin/python3 postprocess.py [--case DIR] [--out DIR] [--assert] [--check-fill]

    --case DIR     the run folder (default: this script's folder)
    --out DIR      output folder (default DIR/results)
    --assert       check the qualitative findings a CI-sized run must show and exit 1 if one fails
                   (Allrun --ci passes it); the checks and their outcome are in summary.json
    --check-fill   only check DEM/post/fill_info.txt against case.json (counts and solid fractions
                   within 5 %) and exit 1 if off (Allrun calls this after the DEM fill)

Reads (DIR = the run folder)
    case.json                                       parameters written by setup_case.py
    DEM/post/fill_info.txt                          the DEM fill (counts, solid fractions, extents)
    CFD/postProcessing/cfdDemCoupling/**/diagnostics.csv   one row per coupling step, written by the
        solver: time, then per class k = 0 (fine), 1 (coarse), all: n_k, sigmaPf_k (eq 21),
        sigmaCol_k (eq 22), wAxial_k (mean axial particle velocity, m/s), front_k, rear_k (max / min
        axial position, m), and from solvers whose DEM exports it sigmaColDem_k (eq 22 with |f_c|
        sampled in the DEM steps, liggghts-case/coupling.lmp; absent in older runs). Several
        start-time folders (a continued run) are merged: a later folder replaces the rows of
        earlier ones from its first time on; only the columns all folders have are kept.
    CFD/postProcessing/cfdDemCoupling/profiles/<t>.csv     z, solidFractionAxis, solidFractionSection,
        solidFraction_0, solidFraction_1 at the profile times
    CFD/postProcessing/cfdDemCoupling/**/coupling.csv      the solver's coupling log (volumes, counts)
    CFD/postProcessing/inletAverages/*/surfaceFieldValue.dat   inlet pressure (optional)
    DEM/post/dump.<step>.txt                         particle dumps every 0.05 s (id type radius x y z ...)
    CFD/log.cfdDemPisoFoam (ExecutionTime), CFD/log.time (/usr/bin/time -v: wall time, peak memory)
Writes DIR/results/: summary.json, diagnostics.png (Fig 8 analogue), profiles.png (Fig 7),
    snapshots.png (Fig 6: particles coloured by class), axial_distribution.png (Fig 6: solid
    fraction per class along the pipe), fronts.png (front, rear and centroid of each group),
    groups.csv (per dump: centroid and 5/50/95 % positions of each group).

Definitions (t_p = sqrt(2 s^2 d / ((s - 1) g)), s = rho_p / rho_f, with d = d_c = 10 mm: 0.0903 s,
the same for every parameter set, so the series share one time axis; t/t_p with d_f is in the
summary too). The paper's advice to ignore t/t_p < 2 (start-up) is followed in every average.
    smoothed sigma      moving average over 0.05 s (100 CFD steps of 5e-4 s)
    sigma_col rise/fall threshold = floor + 0.5 (peak - floor) of the smoothed sigma_col (all
                        particles) over t/t_p >= 2, floor = its 10th percentile, peak = its maximum;
                        the high period is the longest stretch above the threshold: rise = its
                        start, fall = its end (null if it lasts to the end of the run);
                        plateau = mean smoothed sigma_col over the high period;
                        sigma_col_including_startup: the same over t >= 0.02 s (the zones touch at
                        t = 0, so the rise can come during the start-up)
    sigma_pf means      mean over t/t_p >= 2 of sigmaPf_0 (fine) and sigmaPf_1 (coarse)
    w_p / u0            mean over t/t_p >= 2 of wAxial_k / u0, while no particle has left the pipe
    overtaking          first time the fine front (max position) is ahead of the coarse front;
                        also from the dumps: first time the fine 95 % position passes the coarse one
                        and the fine centroid passes the coarse centroid
    profile peaks       local maxima of the on-axis profile (3-bin running mean) with a prominence
                        >= 0.03 and a value >= 0.05
"""
import argparse
import csv
import glob
import json
import math
import os
import re
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
CLASSES = ("fine", "coarse")
SMOOTH_WINDOW_S = 0.05
IGNORE_TP = 2.0
FILL_TOLERANCE = 0.05


# ------------------------------------------------------------------------------- readers --
def read_case(case):
    path = os.path.join(case, "case.json")
    if not os.path.isfile(path):
        sys.exit("postprocess.py: %s not found (run setup_case.py first)" % path)
    with open(path) as f:
        return json.load(f)


def read_key_values(path):
    out = {}
    with open(path) as f:
        for line in f:
            parts = line.split()
            if len(parts) < 2 or parts[0].startswith("#"):
                continue
            try:
                vals = [float(x) for x in parts[1:]]
            except ValueError:
                out[parts[0]] = " ".join(parts[1:])
                continue
            out[parts[0]] = vals[0] if len(vals) == 1 else vals
    return out


def read_segmented_csv(cfd, name):
    """Merge CFD/postProcessing/cfdDemCoupling/**/<name> (one folder per start time) into a dict
    column -> numpy array; rows of a later segment replace earlier rows from its first time on."""
    base = os.path.join(cfd, "postProcessing", "cfdDemCoupling")
    paths = glob.glob(os.path.join(base, "**", name), recursive=True)
    if not paths:
        return None
    segments = []
    for p in paths:
        with open(p) as f:
            rows = list(csv.reader(f))
        if len(rows) < 2:
            continue
        header = [h.strip() for h in rows[0]]
        data = np.array([[float(x) for x in r] for r in rows[1:] if r and len(r) == len(header)], dtype=float)
        if data.size:
            segments.append((data[0, 0], header, data))
    if not segments:
        return None
    segments.sort(key=lambda s: s[0])
    # A run continued with a newer solver can gain columns (sigmaColDem): keep the common ones.
    header = [h for h in segments[0][1] if all(h in seg[1] for seg in segments)]
    merged = np.zeros((0, len(header)))
    for t0, h, data in segments:
        data = data[:, [h.index(c) for c in header]]
        merged = np.vstack([merged[merged[:, 0] < t0 - 1e-12], data])
    return {h: merged[:, j] for j, h in enumerate(header)}


def read_profiles(cfd):
    out = {}
    for p in glob.glob(os.path.join(cfd, "postProcessing", "cfdDemCoupling", "profiles", "*.csv")):
        try:
            t = float(os.path.basename(p)[:-4])
        except ValueError:
            continue
        with open(p) as f:
            rows = list(csv.reader(f))
        if len(rows) < 2:
            continue
        header = [h.strip() for h in rows[0]]
        data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=float)
        out[t] = {h: data[:, j] for j, h in enumerate(header)}
    return dict(sorted(out.items()))


def dump_files(case):
    files = []
    for p in glob.glob(os.path.join(case, "DEM", "post", "dump.*.txt")):
        m = re.search(r"dump\.(\d+)\.txt$", p)
        if m:
            files.append((int(m.group(1)), p))
    return sorted(files)


def read_dump(path):
    """LIGGGHTS custom dump -> dict column -> array (sorted by id)."""
    with open(path) as f:
        lines = f.readlines()
    i = next(k for k, l in enumerate(lines) if l.startswith("ITEM: ATOMS"))
    cols = lines[i].split()[2:]
    body = [l.split() for l in lines[i + 1:] if l.strip()]
    data = np.array(body, dtype=float).reshape(-1, len(cols)) if body else np.zeros((0, len(cols)))
    return {c: data[:, j] for j, c in enumerate(cols)}


def read_inlet_pressure(cfd):
    rows = {}
    for sub in sorted(glob.glob(os.path.join(cfd, "postProcessing", "inletAverages", "*", "surfaceFieldValue.dat"))):
        with open(sub) as f:
            for line in f:
                if line.startswith("#") or not line.strip():
                    continue
                toks = re.findall(r"\([^)]*\)|\S+", line)
                try:
                    rows[round(float(toks[0]), 9)] = float(toks[1])
                except (ValueError, IndexError):
                    continue
    if not rows:
        return None, None
    t = np.array(sorted(rows))
    return t, np.array([rows[k] for k in sorted(rows)])


def read_wall_time(cfd):
    """Solver wall time and peak memory. A continued run appends to the logs: the ExecutionTime
    and ClockTime of the parts (each restarts from 0) and the /usr/bin/time entries are summed."""
    out = {}
    log = os.path.join(cfd, "log.cfdDemPisoFoam")
    parts, last = [], None
    if os.path.isfile(log):
        with open(log, errors="replace") as f:
            for line in f:
                m = re.search(r"ExecutionTime\s*=\s*([0-9.eE+-]+)\s*s\s+ClockTime\s*=\s*([0-9.eE+-]+)", line)
                if m:
                    cur = (float(m.group(1)), float(m.group(2)))
                    if last is not None and cur[1] < last[1]:
                        parts.append(last)
                    last = cur
                m = re.search(r"nProcs\s*:\s*(\d+)", line)
                if m:
                    out["ranks"] = int(m.group(1))
    if last is not None:
        parts.append(last)
        out["execution_time_s"] = sum(p[0] for p in parts)
        out["clock_time_s"] = sum(p[1] for p in parts)
        out["solver_parts"] = len(parts)
    tlog = os.path.join(cfd, "log.time")
    if os.path.isfile(tlog):
        rss, secs_total, cpu = [], 0.0, 0.0
        with open(tlog) as f:
            for line in f:
                m = re.search(r"Maximum resident set size \(kbytes\):\s*(\d+)", line)
                if m:
                    rss.append(int(m.group(1)) / 1024.0)
                m = re.search(r"(User|System) time \(seconds\):\s*([0-9.]+)", line)
                if m:
                    cpu += float(m.group(2))
                m = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\):\s*([0-9:.]+)", line)
                if m:
                    secs = 0.0
                    for x in m.group(1).split(":"):
                        secs = secs * 60.0 + float(x)
                    secs_total += secs
        if rss:
            out["peak_memory_MB_per_process"] = max(rss)
            out["solver_elapsed_s"] = secs_total
            out["solver_cpu_s"] = cpu
    out.setdefault("ranks", 1)
    return out


# ------------------------------------------------------------------------------ analysis --
def check_fill(case, verbose=True):
    p = read_case(case)
    path = os.path.join(case, "DEM", "post", "fill_info.txt")
    if not os.path.isfile(path):
        print("postprocess.py: %s not found" % path)
        return False, {}
    info = read_key_values(path)
    problems, report = [], {}
    for g in CLASSES:
        n, n_t = int(info[g + "_count"]), int(p[g + "_count_target"])
        phi = float(info[g + "_solid_fraction"])
        phi_x = float(info[g + "_solid_fraction_of_extent"])
        report[g] = {"count": n, "count_target": n_t, "solid_fraction": phi, "solid_fraction_of_extent": phi_x,
                     "extent_m": info[g + "_extent_m"]}
        target = p["solid_fraction_initial"]
        if abs(n - n_t) > FILL_TOLERANCE * n_t:
            problems.append("%s count %d is more than 5 %% off the target %d" % (g, n, n_t))
        for label, value in (("solid fraction", phi), ("solid fraction over the particles' extent", phi_x)):
            if abs(value - target) > FILL_TOLERANCE * target:
                problems.append("%s %s %.4f is more than 5 %% off %.3f" % (g, label, value, target))
    vmax = float(info.get("max_speed_after_relaxation_m_s", 0.0))
    if vmax > 0.01:
        problems.append("particles moved during the gravity-free relaxation (max speed %g m/s): overlaps" % vmax)
    if verbose:
        for g in CLASSES:
            r = report[g]
            print("postprocess.py: fill %-6s %5d particles (target %5d), solid fraction %.4f (%.4f over %.4f..%.4f m)"
                  % (g, r["count"], r["count_target"], r["solid_fraction"], r["solid_fraction_of_extent"],
                     r["extent_m"][0], r["extent_m"][1]))
        for msg in problems:
            print("postprocess.py: FILL CHECK FAILED: " + msg)
    return not problems, report


def moving_average(y, n):
    if n <= 1 or y.size < n:
        return y.copy()
    k = np.ones(n) / n
    pad = n // 2
    ypad = np.concatenate([np.full(pad, y[0]), y, np.full(n - 1 - pad, y[-1])])
    return np.convolve(ypad, k, mode="valid")


def high_period(t, y, mask):
    """Rise / fall of y (smoothed) over the masked times, see the module docstring."""
    tt, yy = t[mask], y[mask]
    if yy.size < 10:
        return None
    floor, peak = float(np.percentile(yy, 10)), float(yy.max())
    thr = floor + 0.5 * (peak - floor)
    above = yy > thr
    best, start = (0, None, None), None
    for i, a in enumerate(np.append(above, False)):
        if a and start is None:
            start = i
        elif not a and start is not None:
            if i - start > best[0]:
                best = (i - start, start, i - 1)
            start = None
    if best[1] is None:
        return None
    i0, i1 = best[1], best[2]
    return {
        "floor": floor, "peak": peak, "threshold": thr,
        "t_peak_s": float(tt[int(np.argmax(yy))]),
        "t_rise_s": float(tt[i0]),
        "t_fall_s": None if i1 >= yy.size - 1 else float(tt[i1]),
        "plateau": float(np.mean(yy[i0:i1 + 1])),
        "n_high_periods": int(np.sum(np.diff(np.concatenate([[0], above.astype(int)])) == 1)),
    }


def profile_peaks(z, phi, min_prominence=0.03, min_value=0.05):
    if z.size < 3:
        return []
    s = moving_average(phi, 3)
    peaks = []
    for i in range(1, s.size - 1):
        if s[i] >= s[i - 1] and s[i] > s[i + 1] and s[i] >= min_value:
            left = s[:i + 1][::-1]
            right = s[i:]
            # prominence: drop to the lowest point before a higher value on each side
            def base(side):
                lo = s[i]
                for v in side[1:]:
                    if v > s[i]:
                        break
                    lo = min(lo, v)
                return lo
            prom = s[i] - max(base(left), base(right))
            if prom >= min_prominence:
                peaks.append({"z_m": float(z[i]), "solid_fraction": float(phi[i]), "prominence": float(prom)})
    return peaks


def group_statistics(case, p):
    """Per dump: time, count, centroid and 5/50/95 % axial positions of each class."""
    rows = []
    d_split = 0.5 * (p["fine_diameter_m"] + p["coarse_diameter_m"])
    for step, path in dump_files(case):
        d = read_dump(path)
        t = step * p["dem_dt_s"]
        row = {"time": t}
        if "radius" in d and d["radius"].size:
            coarse = 2.0 * d["radius"] > d_split
        else:
            coarse = np.zeros(0, dtype=bool)
        for k, sel in ((0, ~coarse), (1, coarse)):
            z = d["z"][sel] if "z" in d else np.zeros(0)
            row["n_%d" % k] = int(z.size)
            for name, q in (("p05", 5), ("p50", 50), ("p95", 95)):
                row["%s_%d" % (name, k)] = float(np.percentile(z, q)) if z.size else float("nan")
            row["mean_%d" % k] = float(z.mean()) if z.size else float("nan")
        rows.append(row)
    return rows


def first_time(t, cond):
    idx = np.nonzero(cond)[0]
    return float(t[idx[0]]) if idx.size else None


def analyse(case, out_dir, do_assert=False):
    p = read_case(case)
    cfd = os.path.join(case, "CFD")
    os.makedirs(out_dir, exist_ok=True)
    fill_ok, fill = check_fill(case, verbose=False)
    diag = read_segmented_csv(cfd, "diagnostics.csv")
    coupling = read_segmented_csv(cfd, "coupling.csv")
    profiles = read_profiles(cfd)
    groups = group_statistics(case, p)
    wall = read_wall_time(cfd)
    u0 = p["u0_m_s"]
    tp_c, tp_f = p["t_p_coarse_s"], p["t_p_fine_s"]
    L = p["pipe_length_m"]
    vp = {0: math.pi * p["fine_diameter_m"] ** 3 / 6.0, 1: math.pi * p["coarse_diameter_m"] ** 3 / 6.0}

    s = {"case": "binarySegregation", "run": os.path.basename(os.path.abspath(case)), "parameters": p,
         "fill": fill, "fill_ok": fill_ok, "time_scale": {
             "t_p_used": "t_p of the coarse particles (d_c = 10 mm)", "t_p_s": tp_c, "t_p_fine_s": tp_f},
         "wall_time": wall}

    if diag is None:
        s["error"] = "no diagnostics.csv (the solver wrote no diagnostics)"
        write_summary(out_dir, s)
        print("postprocess.py: no CFD/postProcessing/cfdDemCoupling/**/diagnostics.csv; wrote a partial summary")
        return s, (not do_assert)
    t = diag["time"]
    tau = t / tp_c
    dt_cfd = float(np.median(np.diff(t))) if t.size > 1 else p["cfd_dt_s"]
    nwin = max(1, int(round(SMOOTH_WINDOW_S / dt_cfd)))
    after = tau >= IGNORE_TP
    n_all0 = diag["n_all"][0]
    intact = diag["n_all"] >= n_all0 - 0.5          # no particle has left the pipe yet
    first_loss = first_time(t, ~intact)
    smooth = {key: moving_average(diag[key], nwin) for key in diag if key != "time"}

    # sigma_col rise and fall, sigma_pf means, velocities
    hp = high_period(t, smooth["sigmaCol_all"], after)
    if hp:
        for k in ("t_peak_s", "t_rise_s", "t_fall_s"):
            hp[k.replace("_s", "_over_tp")] = None if hp[k] is None else hp[k] / tp_c
    s["sigma_col"] = hp
    # the same over the whole run after the first 0.02 s (the zones touch at t = 0, so the rise
    # can fall into the start-up that the paper ignores)
    hp0 = high_period(t, smooth["sigmaCol_all"], t >= 0.02)
    if hp0:
        for k in ("t_peak_s", "t_rise_s", "t_fall_s"):
            hp0[k.replace("_s", "_over_tp")] = None if hp0[k] is None else hp0[k] / tp_c
    s["sigma_col_including_startup"] = hp0
    s["sigma_col_mean_all"] = float(np.mean(diag["sigmaCol_all"][after])) if after.any() else None
    s["sigma_col_mean"] = {c: float(np.mean(diag["sigmaCol_%d" % k][after])) if after.any() else None
                           for k, c in enumerate(CLASSES)}
    s["sigma_pf_mean"] = {c: float(np.mean(diag["sigmaPf_%d" % k][after])) if after.any() else None
                          for k, c in enumerate(CLASSES)}
    if "sigmaColDem_all" in diag and after.any():
        # sigma_col with |f_c| sampled at every DEM step: means as above, and its plateau over the
        # high period of the step-averaged sigma_col (the same window, for the ratio of the two).
        dem = {"mean_all": float(np.mean(diag["sigmaColDem_all"][after])),
               "mean": {c: float(np.mean(diag["sigmaColDem_%d" % k][after])) for k, c in enumerate(CLASSES)}}
        if hp:
            window = (t >= hp["t_rise_s"]) & (t <= (t[-1] if hp["t_fall_s"] is None else hp["t_fall_s"]))
            dem["plateau_in_sigma_col_window"] = float(np.mean(smooth["sigmaColDem_all"][window]))
        s["sigma_col_dem"] = dem
    if after.any():
        s["sigma_pf_fine_above_coarse_fraction_of_time"] = float(np.mean(
            smooth["sigmaPf_0"][after] > smooth["sigmaPf_1"][after]))
    sel_w = after & intact
    s["w_over_u0_mean"] = {c: float(np.mean(diag["wAxial_%d" % k][sel_w]) / u0) if sel_w.any() else None
                           for k, c in enumerate(CLASSES)}
    s["w_over_u0_averaging_window_s"] = [float(t[sel_w][0]), float(t[sel_w][-1])] if sel_w.any() else None

    # overtaking
    ahead = diag["front_0"] > diag["front_1"]
    t_over = first_time(t, ahead & (diag["n_0"] > 0) & (diag["n_1"] > 0))
    over = {"t_fine_front_ahead_s": t_over,
            "t_fine_front_ahead_over_tp": None if t_over is None else t_over / tp_c,
            "fine_front_lead_at_end_m": float(diag["front_0"][-1] - diag["front_1"][-1]),
            "max_fine_front_lead_m": float(np.max(diag["front_0"] - diag["front_1"]))}
    if groups:
        gt = np.array([g["time"] for g in groups])
        p95 = np.array([g["p95_0"] - g["p95_1"] for g in groups])
        cen = np.array([g["mean_0"] - g["mean_1"] for g in groups])
        over["t_fine_p95_ahead_s"] = first_time(gt, p95 > 0)
        over["t_fine_centroid_ahead_s"] = first_time(gt, cen > 0)
        over["fine_p95_lead_at_end_m"] = float(p95[-1])
        over["fine_centroid_lead_at_end_m"] = float(cen[-1])
    s["overtaking"] = over
    s["first_particle_leaves_s"] = first_loss

    # profiles (Fig 7)
    prof_summary = {}
    for tp_, pr in profiles.items():
        z, ax, sec = pr["z"], pr["solidFractionAxis"], pr["solidFractionSection"]
        i = int(np.argmax(ax)) if ax.size else 0
        prof_summary["%g" % tp_] = {
            "peak_axis_solid_fraction": float(ax[i]) if ax.size else None,
            "peak_axis_z_m": float(z[i]) if ax.size else None,
            "peak_section_solid_fraction": float(sec.max()) if sec.size else None,
            "peak_section_z_m": float(z[int(np.argmax(sec))]) if sec.size else None,
            "axis_peaks": profile_peaks(z, ax),
        }
    s["profiles"] = prof_summary
    s["peak_at_0.5s"] = prof_summary.get("0.5")

    # conservation (coupling log)
    cons = {}
    if coupling is not None:
        coupling = {k: v[coupling["solidVolume"] > 0] for k, v in coupling.items()}   # rows with particles
        held = coupling["fieldSolidVolume"] + coupling["clippedVolume"]
        cons["max_rel_volume_error"] = float(np.max(np.abs(held - coupling["solidVolume"]) / coupling["solidVolume"]))
        n = coupling["nParticles"]
        keep = n >= n[0] - 0.5              # none deleted yet ...
        if "nLost" in coupling:
            keep &= coupling["nLost"] < 0.5  # ... and none above the outlet (outside the mesh)
        v_expected = fill["fine"]["count"] * vp[0] + fill["coarse"]["count"] * vp[1] if fill else None
        if v_expected:
            cons["max_rel_solid_volume_drift_while_none_left"] = float(np.max(
                np.abs(coupling["solidVolume"][keep] - v_expected) / v_expected))
        cons["nLost_max"] = int(np.max(coupling["nLost"])) if "nLost" in coupling else None
        cons["max_clipped_volume_fraction"] = float(np.max(coupling["clippedVolume"] / coupling["solidVolume"]))
        if "maxSolidFractionUnclipped" in coupling:
            cons["max_unclipped_solid_fraction"] = float(np.max(coupling["maxSolidFractionUnclipped"]))
    cons["particles_initial"] = int(n_all0)
    cons["particles_final"] = int(diag["n_all"][-1])
    cons["count_constant_while_none_left"] = bool(np.all(diag["n_all"][intact] == n_all0))
    s["conservation"] = cons

    # pressure drop over the pipe (kinematic p at the inlet, p = 0 at the outlet)
    tp_in, p_in = read_inlet_pressure(cfd)
    if tp_in is not None:
        rho_f = p["fluid_density_kg_m3"]
        area = math.pi * (0.5 * p["pipe_diameter_m"]) ** 2
        w = (fill["fine"]["count"] * vp[0] + fill["coarse"]["count"] * vp[1]) * (
            p["particle_density_kg_m3"] - rho_f) * p["gravity_m_s2"] / area
        sel = tp_in / tp_c >= IGNORE_TP
        s["pressure_drop"] = {"mean_inlet_pressure_Pa": float(np.mean(rho_f * p_in[sel])) if sel.any() else None,
                              "all_particles_buoyant_weight_per_area_Pa": w}

    # CI checks
    checks = ci_checks(s, diag, smooth, t, p)
    s["checks"] = checks
    write_summary(out_dir, s)
    write_groups_csv(out_dir, groups)
    plot_run(out_dir, s, diag, smooth, profiles, case, p, groups)
    ok = all(c["pass"] for c in checks.values())
    return s, ok or not do_assert


def ci_checks(s, diag, smooth, t, p):
    """The qualitative findings a CI-sized run asserts (see README)."""
    checks = {}
    checks["fill_within_5pct"] = {"pass": bool(s["fill_ok"])}
    cons = s["conservation"]
    checks["particle_count_conserved_while_none_left"] = {
        "pass": bool(cons["count_constant_while_none_left"]),
        "initial": cons["particles_initial"], "final": cons["particles_final"]}
    vol = cons.get("max_rel_volume_error")
    drift = cons.get("max_rel_solid_volume_drift_while_none_left")
    checks["volume_conserved"] = {
        "pass": vol is not None and vol < 1e-9 and drift is not None and drift < 1e-9,
        "max_rel_volume_error": vol, "max_rel_solid_volume_drift": drift}
    over = s["overtaking"]
    ahead_s = float(np.sum((diag["front_0"] > diag["front_1"]) & (diag["n_0"] > 0) & (diag["n_1"] > 0))) \
        * (float(np.median(np.diff(t))) if t.size > 1 else 0.0)
    checks["fines_overtake_coarse"] = {
        "pass": over["t_fine_front_ahead_s"] is not None and ahead_s >= 0.05,
        "definition": "the fine front (max position) is ahead of the coarse front for >= 0.05 s in total",
        "t_fine_front_ahead_s": over["t_fine_front_ahead_s"], "time_ahead_s": ahead_s,
        "max_fine_front_lead_m": over["max_fine_front_lead_m"]}
    # sigma_col rises when the groups meet. The zones touch at t = 0, and the fines, which follow the
    # flow faster, push into the coarse group at once: the smoothed sigma_col (all) must reach
    # >= 1.5 x the lowest value before it (after the first 0.02 s), at a time when the fine front is
    # inside the coarse group (more than d_c beyond the coarse rear).
    y = smooth["sigmaCol_all"]
    start = t >= 0.02
    if start.sum() > 10:
        ys, ts = y[start], t[start]
        running_min = np.minimum.accumulate(ys)
        ratio = ys / np.maximum(running_min, 1e-12)
        inside = (diag["front_0"][start] - diag["rear_1"][start]) > p["coarse_diameter_m"]
        ratio_inside = np.where(inside, ratio, 0.0)
        i = int(np.argmax(ratio_inside))
        checks["sigma_col_rises"] = {
            "pass": bool(ratio_inside[i] >= 1.5),
            "definition": "smoothed sigma_col reaches >= 1.5 x its running minimum while the fine front "
                          "is inside the coarse group",
            "rise_ratio": float(ratio_inside[i]), "t_s": float(ts[i]), "t_over_tp": float(ts[i] / p["t_p_coarse_s"]),
            "sigma_col": float(ys[i]), "running_min": float(running_min[i])}
    else:
        checks["sigma_col_rises"] = {"pass": False, "reason": "run too short"}
    return checks


def write_summary(out_dir, s):
    with open(os.path.join(out_dir, "summary.json"), "w") as f:
        json.dump(s, f, indent=2)


def write_groups_csv(out_dir, groups):
    if not groups:
        return
    keys = list(groups[0].keys())
    with open(os.path.join(out_dir, "groups.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        for g in groups:
            w.writerow(["%.6g" % g[k] for k in keys])


# ------------------------------------------------------------------------------- figures --
def label_of(p):
    return "u0 = %g m/s, d_f = %g mm, %s" % (p["u0_m_s"], p["fine_diameter_m"] * 1e3, p["voidage_model"])


def plot_run(out_dir, s, diag, smooth, profiles, case, p, groups):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    tp_c = p["t_p_coarse_s"]
    t = diag["time"]
    tau = t / tp_c
    title = label_of(p)

    # Fig 8 analogue
    fig, ax = plt.subplots(figsize=(8, 4.8))
    ax.plot(tau, diag["sigmaCol_all"], color="C3", lw=0.4, alpha=0.3)
    ax.plot(tau, smooth["sigmaCol_all"], color="C3", lw=1.6, label="$\\sigma_{col}$, all particles")
    if "sigmaColDem_all" in smooth:
        ax.plot(tau, smooth["sigmaColDem_all"], color="C2", lw=1.6,
                label="$\\sigma_{col}$, all, |f$_c$| at every DEM step")
    ax.plot(tau, smooth["sigmaPf_0"], color="C0", lw=1.4, label="$\\sigma_{pf}$, fine")
    ax.plot(tau, smooth["sigmaPf_1"], color="C1", lw=1.4, label="$\\sigma_{pf}$, coarse")
    hp = s.get("sigma_col")
    if hp:
        ax.axvline(hp["t_rise_over_tp"], color="C3", ls=":", lw=1)
        if hp["t_fall_over_tp"] is not None:
            ax.axvline(hp["t_fall_over_tp"], color="C3", ls=":", lw=1)
    ax.axvspan(0, IGNORE_TP, color="0.9", label="start-up ($t/t_p$ < 2)")
    ax.set_xlabel("$t/t_p$ ($t_p$ = %.4f s, d = d$_c$)" % tp_c)
    ax.set_ylabel("force / buoyant weight (-)")
    ax.set_title("Fig 8 analogue: collision and fluid forces\n" + title)
    after = tau >= IGNORE_TP
    top = max(np.percentile(smooth["sigmaCol_all"][after], 99.5) if after.any() else 1.0,
              np.percentile(smooth["sigmaPf_0"][after], 99.5) if after.any() else 1.0) * 1.3
    ax.set_ylim(0, top)
    ax.set_xlim(0, tau[-1])
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "diagnostics.png"), dpi=120)
    plt.close(fig)

    # Fig 7 analogue
    if profiles:
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), sharey=True)
        cmap = plt.get_cmap("viridis")
        n = len(profiles)
        for i, (tp_, pr) in enumerate(profiles.items()):
            col = cmap(i / max(1, n - 1))
            axes[0].plot(pr["z"], pr["solidFractionAxis"], color=col, lw=1.1, label="t = %g s" % tp_)
            axes[1].plot(pr["z"], pr["solidFractionSection"], color=col, lw=1.1, label="t = %g s" % tp_)
        axes[0].set_title("on the axis (cells within 10 mm)")
        axes[1].set_title("cross-section average")
        for a in axes:
            a.set_xlabel("z (m)")
            a.grid(alpha=0.3)
            a.set_xlim(0, p["pipe_length_m"])
        axes[0].set_ylabel("solid fraction (voidage field) (-)")
        axes[1].legend(fontsize=7, ncol=2)
        fig.suptitle("Fig 7 analogue: axial solid-fraction profiles, " + title)
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, "profiles.png"), dpi=120)
        plt.close(fig)

    files = dump_files(case)
    if files:
        snapshots_figure(plt, files, p, title, os.path.join(out_dir, "snapshots.png"))
        axial_distribution_figure(plt, files, p, title, os.path.join(out_dir, "axial_distribution.png"))

    # fronts
    fig, ax = plt.subplots(figsize=(8, 4.8))
    for k, c, col in ((0, "fine", "C0"), (1, "coarse", "C1")):
        ax.plot(t, diag["front_%d" % k], color=col, lw=1.2, label="%s front (max z)" % c)
        ax.plot(t, diag["rear_%d" % k], color=col, lw=1.2, ls="--", label="%s rear (min z)" % c)
    if groups:
        gt = [g["time"] for g in groups]
        for k, col in ((0, "C0"), (1, "C1")):
            ax.plot(gt, [g["mean_%d" % k] for g in groups], color=col, marker="o", ms=2.5, lw=0.8, ls=":",
                    label="%s centroid (dumps)" % CLASSES[k])
    ax.set_xlabel("t (s)")
    ax.set_ylabel("axial position z (m)")
    ax.set_title("Front, rear and centroid of each group\n" + title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "fronts.png"), dpi=120)
    plt.close(fig)


def pick_snapshot_times(files, p, n=10):
    steps = np.array([s for s, _ in files])
    times = steps * p["dem_dt_s"]
    want = np.linspace(0.0, times[-1], n)
    idx = sorted(set(int(np.argmin(np.abs(times - w))) for w in want))
    return [(times[i], files[i][1]) for i in idx]


def snapshots_figure(plt, files, p, title, path, n=10):
    chosen = pick_snapshot_times(files, p, n)
    fig, axes = plt.subplots(1, len(chosen), figsize=(1.25 * len(chosen) + 1.5, 7.5), sharey=True)
    axes = np.atleast_1d(axes)
    d_split = 0.5 * (p["fine_diameter_m"] + p["coarse_diameter_m"])
    zmax = 0.0
    data = []
    for tt, f in chosen:
        d = read_dump(f)
        data.append((tt, d))
        if d["z"].size:
            zmax = max(zmax, float(d["z"].max()))
    zmax = min(p["pipe_length_m"], zmax + 0.05)
    R = 0.5 * p["pipe_diameter_m"]
    for ax, (tt, d) in zip(axes, data):
        coarse = 2.0 * d["radius"] > d_split
        # a slab |y| < 2 d_c through the axis, seen from the side
        slab = np.abs(d["y"]) < 2.0 * p["coarse_diameter_m"]
        ax.scatter(d["x"][slab & ~coarse], d["z"][slab & ~coarse], s=0.6, color="C0", lw=0)
        ax.scatter(d["x"][slab & coarse], d["z"][slab & coarse], s=3.0, color="C1", lw=0)
        ax.set_xlim(-R, R)
        ax.set_ylim(0, zmax)
        ax.set_xticks([])
        ax.set_title("%.2f s" % tt, fontsize=8)
    axes[0].set_ylabel("z (m)")
    fig.legend(handles=[plt.Line2D([], [], ls="", marker="o", color="C0", label="fine (d_f = %g mm)" % (p["fine_diameter_m"] * 1e3)),
                        plt.Line2D([], [], ls="", marker="o", color="C1", label="coarse (d_c = 10 mm)")],
               loc="lower center", ncol=2, fontsize=8)
    fig.suptitle("Fig 6 analogue: particles in a 40 mm slab through the axis (pipe width 100 mm, x not to scale)\n"
                 + title, fontsize=9)
    fig.tight_layout(rect=(0, 0.04, 1, 0.95))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def axial_distribution_figure(plt, files, p, title, path, n=8, bin_width=0.02):
    chosen = pick_snapshot_times(files, p, n)
    d_split = 0.5 * (p["fine_diameter_m"] + p["coarse_diameter_m"])
    area = math.pi * (0.5 * p["pipe_diameter_m"]) ** 2
    edges = np.arange(0.0, p["pipe_length_m"] + bin_width, bin_width)
    zc = 0.5 * (edges[1:] + edges[:-1])
    fig, axes = plt.subplots(len(chosen), 1, figsize=(9, 1.3 * len(chosen) + 1.2), sharex=True)
    axes = np.atleast_1d(axes)
    zmax = 0.0
    for ax, (tt, f) in zip(axes, chosen):
        d = read_dump(f)
        coarse = 2.0 * d["radius"] > d_split
        vol = 4.0 / 3.0 * math.pi * d["radius"] ** 3
        for sel, col, lab in ((~coarse, "C0", "fine"), (coarse, "C1", "coarse")):
            h, _ = np.histogram(d["z"][sel], bins=edges, weights=vol[sel])
            ax.fill_between(zc, h / (area * bin_width), step="mid", color=col, alpha=0.5, label=lab)
        if d["z"].size:
            zmax = max(zmax, float(d["z"].max()))
        ax.text(0.01, 0.8, "t = %.2f s" % tt, transform=ax.transAxes, fontsize=8)
        ax.set_ylim(0, 0.45)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("z (m)")
    axes[len(axes) // 2].set_ylabel("solid fraction per class (particle volume / pipe volume, %g mm bins)"
                                    % (bin_width * 1e3), fontsize=8)
    axes[-1].set_xlim(0, min(p["pipe_length_m"], zmax + 0.1))
    fig.suptitle("Fig 6 analogue: axial distribution of each class\n" + title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default=HERE)
    ap.add_argument("--out", default=None)
    ap.add_argument("--assert", dest="do_assert", action="store_true")
    ap.add_argument("--check-fill", action="store_true")
    a = ap.parse_args()
    case = os.path.abspath(a.case)
    if a.check_fill:
        ok, _ = check_fill(case)
        sys.exit(0 if ok else 1)
    s, ok = analyse(case, a.out or os.path.join(case, "results"), a.do_assert)
    if "error" in s:
        sys.exit(0 if ok else 1)

    def f(x, spec="%.3g"):
        return "n/a" if x is None else spec % x
    hp = s.get("sigma_col") or {}
    pk = s.get("peak_at_0.5s") or {}
    print("postprocess.py: %s" % label_of(s["parameters"]))
    print("  peak on-axis solid fraction at 0.5 s: %s at z = %s m" % (f(pk.get("peak_axis_solid_fraction")),
                                                                    f(pk.get("peak_axis_z_m"))))
    print("  sigma_col rise / fall at t/t_p = %s / %s, plateau %s; mean sigma_pf fine %s, coarse %s"
          % (f(hp.get("t_rise_over_tp")), f(hp.get("t_fall_over_tp")), f(hp.get("plateau")),
             f(s["sigma_pf_mean"]["fine"]), f(s["sigma_pf_mean"]["coarse"])))
    print("  w/u0 fine %s, coarse %s; fine front ahead of the coarse front from t = %s s"
          % (f(s["w_over_u0_mean"]["fine"]), f(s["w_over_u0_mean"]["coarse"]),
             f(s["overtaking"]["t_fine_front_ahead_s"])))
    w = s["wall_time"]
    print("  wall time %s s (solver ExecutionTime %s s), peak memory %s MB per process"
          % (f(w.get("solver_elapsed_s"), "%.0f"), f(w.get("execution_time_s"), "%.0f"),
             f(w.get("peak_memory_MB_per_process"), "%.0f")))
    for name, c in s["checks"].items():
        print("  check %-42s %s" % (name, "pass" if c["pass"] else "FAIL"))
    if not ok:
        print("postprocess.py: a qualitative check failed (see results/summary.json 'checks')")
        sys.exit(1)


if __name__ == "__main__":
    main()
