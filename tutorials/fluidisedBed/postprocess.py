#!/usr/bin/python3
"""Post-processing of the fluidised-bed case: bed pressure drop vs superficial inlet velocity.

    /usr/bin/python3 postprocess.py [--case DIR] [--out DIR]

Reads (DIR = this script's folder by default)
    CFD/postProcessing/inletAverages/<startTime>/surfaceFieldValue.dat   Time, areaAverage(p), areaAverage(U)
    CFD/postProcessing/outletAverages/<startTime>/surfaceFieldValue.dat  Time, areaAverage(p)
        (several <startTime> folders of a restarted run are merged; a later folder replaces the
        rows of earlier ones from its first time on)
    CFD/constant/transportProperties (nu, rho), DEM/parameters.lmp (Hpipe), DEM/post/bed_info.txt
    CFD/log.cfdDemPisoFoam (last ExecutionTime), CFD/postProcessing/cfdDemCoupling/**/coupling.csv (optional)
Writes DIR/results/pressure_drop.csv, pressure_drop.png, summary.json.

Definitions
    dp_raw   = rho_f (p_inlet - p_outlet), p the kinematic modified pressure (p - rho g.x)/rho.
    dp       = dp_raw - rho_f L_eff dU/dt: the fluid-inertia part of the ramp removed,
               L_eff = (Hpipe - H) + H/eps (interstitial velocity U/eps inside the bed).
    W        = N V_p (rho_p - rho_f) g / A, A = inlet area from the functionObject header
               (the mesh is area-preserving, so A = pi R^2 and W = (1-eps)(rho_p-rho_f) g H).
    plateau  = mean dp for U >= 1.2 u_mf,measured (first guess: the top 20 % of the U range).
    u_mf,measured = intersection of the fixed-bed branch with the plateau: dp = a U + b U^2
               (Ergun's form, through the origin) fitted to the points with 0.05 U_max <= U and
               U below the first U where the binned dp reaches 0.8 x plateau; solved for dp = plateau.
               (The first U where the binned dp reaches 0.95 x plateau is reported as well.)
    ergun_rel_error_below_umf = mean |dp - dp_Ergun| / dp_Ergun of the binned means (40 bins over the
               U range) with 0.1 u_mf,Ergun <= U <= 0.8 u_mf,Ergun (every time step: *_every_step).
Acceptance: |plateau - W| <= 5 % W; Ergun error <= 10 %; |u_mf,measured - u_mf,Ergun| <= 15 % u_mf,Ergun.
"""
import argparse
import csv
import glob
import importlib.util
import json
import math
import os
import pathlib
import re
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
# The modules the tutorials share are in tutorials/common of the repository: REPO_ROOT's if it is set
# (Allrun exports it, so that a run folder copied out of the repository finds them), else the nearest
# one above this script (Python imports a module from the first folder on sys.path that holds it).
REPO_CANDIDATES = ([os.path.abspath(os.environ["REPO_ROOT"])] if os.environ.get("REPO_ROOT")
                   else [HERE, *map(str, pathlib.Path(HERE).parents)])
sys.path[:0] = [os.path.join(d, "tutorials", "common") for d in REPO_CANDIDATES]
if importlib.util.find_spec("analytic") is None:
    sys.exit("postprocess.py: cannot find tutorials/common/analytic.py above %s; set REPO_ROOT" % HERE)
import analytic  # noqa: E402
from case_readers import read_foam_scalar, read_lmp_variables  # noqa: E402

G = 9.81
TOL_PLATEAU, TOL_ERGUN, TOL_UMF = 0.05, 0.10, 0.15


# ------------------------------------------------------------------------------- readers --
def read_key_values(path):
    out = {}
    with open(path) as f:
        for line in f:
            parts = line.split()
            if len(parts) >= 2 and not parts[0].startswith("#"):
                try:
                    out[parts[0]] = float(parts[1])
                except ValueError:
                    out[parts[0]] = parts[1]
    return out


def _token_values(tok):
    if tok.startswith("("):
        return [float(x) for x in tok.strip("()").split()]
    return [float(tok)]


def read_surface_field_value(function_dir):
    """Merge <function_dir>/<startTime>/surfaceFieldValue.dat. Returns (columns, area) with
    columns a dict name -> numpy array (vectors as (n,3)), 'Time' included."""
    folders = []
    for sub in glob.glob(os.path.join(function_dir, "*")):
        path = os.path.join(sub, "surfaceFieldValue.dat")
        try:
            t0 = float(os.path.basename(sub))
        except ValueError:
            continue
        if os.path.isfile(path):
            folders.append((t0, path))
    if not folders:
        raise FileNotFoundError("no <startTime>/surfaceFieldValue.dat under %s" % function_dir)
    folders.sort()
    names, rows, area = None, [], None
    for _, path in folders:
        these = []
        with open(path) as f:
            for line in f:
                if line.startswith("#"):
                    m = re.match(r"#\s*Area\s*:\s*([-+0-9.eE]+)", line)
                    if m:
                        area = float(m.group(1))
                    if re.match(r"#\s*Time\b", line):
                        names = line.lstrip("#").split()
                    continue
                toks = re.findall(r"\([^)]*\)|\S+", line)
                if toks:
                    these.append([_token_values(t) for t in toks])
        if these:
            t_first = these[0][0][0]
            rows = [r for r in rows if r[0][0] < t_first - 1e-12] + these
    if names is None or not rows:
        raise ValueError("no header/data in %s" % function_dir)
    cols = {}
    for j, name in enumerate(names):
        vals = [r[j] for r in rows if len(r) > j]
        if len(vals) != len(rows):
            raise ValueError("ragged rows in %s" % function_dir)
        arr = np.array(vals, dtype=float)
        cols[name] = arr[:, 0] if arr.shape[1] == 1 else arr
    return cols, area


def last_execution_time(log_path):
    exe = clock = None
    if not os.path.isfile(log_path):
        return None, None
    with open(log_path, errors="replace") as f:
        for line in f:
            m = re.search(r"ExecutionTime\s*=\s*([0-9.eE+-]+)\s*s\s+ClockTime\s*=\s*([0-9.eE+-]+)", line)
            if m:
                exe, clock = float(m.group(1)), float(m.group(2))
    return exe, clock


def read_coupling_csv(cfd):
    paths = sorted(glob.glob(os.path.join(cfd, "postProcessing", "cfdDemCoupling", "**", "coupling.csv"), recursive=True))
    if not paths:
        return None
    rows = []
    for p in paths:
        with open(p) as f:
            rows += list(csv.DictReader(f))
    if not rows:
        return None

    def col(name):
        try:
            return np.array([float(r[name]) for r in rows])
        except (KeyError, ValueError):
            return None
    out = {"file": os.path.relpath(paths[-1], cfd), "rows": len(rows)}
    for name, fn in (("nParticles", lambda a: int(a[-1])), ("nLost", lambda a: int(a[-1])),
                     ("alphaMin", lambda a: float(a.min())), ("alphaMax", lambda a: float(a.max())),
                     ("clippedVolume", lambda a: float(a.max()))):
        a = col(name)
        if a is not None and a.size:
            out[{"nParticles": "final_nParticles", "nLost": "final_nLost", "alphaMin": "min_alphaMin",
                 "alphaMax": "max_alphaMax", "clippedVolume": "max_clippedVolume"}[name]] = fn(a)
    return out


# ------------------------------------------------------------------------------ analysis --
def binned(u, dp, nbins=40):
    edges = np.linspace(u.min(), u.max(), nbins + 1)
    idx = np.clip(np.digitize(u, edges) - 1, 0, nbins - 1)
    ub, db = [], []
    for k in range(nbins):
        sel = idx == k
        if sel.sum() >= 1:
            ub.append(u[sel].mean())
            db.append(dp[sel].mean())
    return np.array(ub), np.array(db)


def knee(u, dp, ub, db, plateau):
    """Intersection of the fitted fixed-bed branch a U + b U^2 with the plateau level."""
    umax = u.max()
    reach = np.nonzero(db >= 0.8 * plateau)[0]
    u_top = ub[reach[0]] if reach.size else umax
    sel = (u >= 0.05 * umax) & (u < u_top)
    if sel.sum() < 3:
        return None, None, u_top
    A = np.column_stack([u[sel], u[sel] ** 2])
    (a, b), *_ = np.linalg.lstsq(A, dp[sel], rcond=None)
    if abs(b) < 1e-30 * max(abs(a), 1e-300):
        um = plateau / a if a > 0 else None
    else:
        disc = a * a + 4.0 * b * plateau
        um = (-a + math.sqrt(disc)) / (2.0 * b) if disc >= 0 else None
    if um is not None and not (0.0 < um < 10.0 * umax):
        um = None
    return um, (float(a), float(b)), u_top


def analyse(case, out_dir):
    cfd = os.path.join(case, "CFD")
    bed = read_key_values(os.path.join(case, "DEM", "post", "bed_info.txt"))
    lmp = read_lmp_variables(os.path.join(case, "DEM", "parameters.lmp"))
    nu = read_foam_scalar(os.path.join(cfd, "constant", "transportProperties"), "nu")
    rho_f = read_foam_scalar(os.path.join(cfd, "constant", "transportProperties"), "rho")
    mu = nu * rho_f
    d = float(bed["particle_diameter_m"])
    rho_p = float(bed["particle_density_kg_m3"])
    R = float(bed["pipe_radius_m"])
    n_p = int(bed["particle_count"])
    H = float(bed["bed_height_m"])
    h_pipe = float(lmp.get("Hpipe", 0.055))
    vp = math.pi * d ** 3 / 6.0
    a_pipe = math.pi * R * R
    eps = 1.0 - n_p * vp / (a_pipe * H)

    inl, a_in = read_surface_field_value(os.path.join(cfd, "postProcessing", "inletAverages"))
    outl, _ = read_surface_field_value(os.path.join(cfd, "postProcessing", "outletAverages"))
    area = a_in if a_in else a_pipe
    t_in, t_out = inl["Time"], outl["Time"]
    common, i_in, i_out = np.intersect1d(np.round(t_in, 9), np.round(t_out, 9), return_indices=True)
    if common.size < 10:
        sys.exit("postprocess.py: fewer than 10 common time rows in inlet/outlet averages")
    t = t_in[i_in]
    p_in = inl["areaAverage(p)"][i_in]
    p_out = outl["areaAverage(p)"][i_out]
    uvec = inl["areaAverage(U)"][i_in]
    u = uvec[:, 2] if uvec.ndim == 2 else uvec
    dp_raw = rho_f * (p_in - p_out)
    l_eff = (h_pipe - H) + H / eps
    dudt = np.gradient(u, t) if t.size > 2 else np.zeros_like(u)
    dp_inertia = rho_f * l_eff * dudt
    dp = dp_raw - dp_inertia

    w_mesh = n_p * vp * (rho_p - rho_f) * G / area
    w_formula = (1.0 - eps) * (rho_p - rho_f) * G * H        # = N V_p (rho_p-rho_f) g / (pi R^2)
    u_e = analytic.u_mf_ergun(eps, d, rho_p, rho_f, mu, G)
    u_wy = analytic.u_mf_wen_yu(d, rho_p, rho_f, mu, G)

    pos = u > 0
    ub, db = binned(u[pos], dp[pos]) if pos.sum() > 10 else (u, dp)
    umax = u.max()
    top = u >= 0.8 * umax
    plateau = float(np.mean(dp[top])) if top.any() else float("nan")
    u_mf = fit = None
    for _ in range(3):
        u_mf, fit, u_top = knee(u[pos], dp[pos], ub, db, plateau)
        if u_mf is None:
            break
        sel = u >= 1.2 * u_mf
        if sel.sum() < max(5, 0.05 * u.size):
            break
        plateau = float(np.mean(dp[sel]))
    sel_pl = (u >= 1.2 * u_mf) if u_mf is not None else top
    if sel_pl.sum() < max(5, 0.05 * u.size):
        sel_pl = top
    plateau_std = float(np.std(dp[sel_pl])) if sel_pl.any() else float("nan")
    reach95 = np.nonzero(db >= 0.95 * plateau)[0]
    u_95 = float(ub[reach95[0]]) if reach95.size else None

    dp_erg = analytic.ergun_pressure_drop(u, eps, d, H, rho_f, mu)
    below = (u >= 0.1 * u_e) & (u <= 0.8 * u_e)
    below_b = (ub >= 0.1 * u_e) & (ub <= 0.8 * u_e)
    erg_err = erg_bias = erg_err_raw = None
    if below_b.sum() >= 3:
        erg_b = analytic.ergun_pressure_drop(ub[below_b], eps, d, H, rho_f, mu)
        rel = (db[below_b] - erg_b) / erg_b
        erg_err, erg_bias = float(np.mean(np.abs(rel))), float(np.mean(rel))
    if below.sum() >= 3:
        erg_err_raw = float(np.mean(np.abs((dp[below] - dp_erg[below]) / dp_erg[below])))

    exe, clock = last_execution_time(os.path.join(cfd, "log.cfdDemPisoFoam"))
    coupling = read_coupling_csv(cfd)

    def ok(x):
        return bool(x) if x is not None else False
    plateau_err = abs(plateau - w_mesh) / w_mesh if np.isfinite(plateau) else None
    umf_err = abs(u_mf - u_e) / u_e if u_mf is not None else None
    passes = {
        "plateau_within_5pct_of_buoyant_weight": ok(plateau_err is not None and plateau_err <= TOL_PLATEAU),
        "plateau_rel_error": plateau_err,
        "dp_below_umf_within_10pct_of_ergun": ok(erg_err is not None and erg_err <= TOL_ERGUN),
        "ergun_rel_error": erg_err,
        "umf_within_15pct_of_ergun": ok(umf_err is not None and umf_err <= TOL_UMF),
        "umf_rel_error": umf_err,
    }
    passes["all"] = (passes["plateau_within_5pct_of_buoyant_weight"] and passes["dp_below_umf_within_10pct_of_ergun"]
                     and passes["umf_within_15pct_of_ergun"])

    summary = {
        "case": "fluidisedBed",
        "particle_diameter_m": d,
        "particle_density_kg_m3": rho_p,
        "fluid_density_kg_m3": rho_f,
        "fluid_viscosity_Pa_s": mu,
        "pipe_radius_m": R,
        "inlet_area_m2": area,
        "particle_count": n_p,
        "bed_height_m": H,
        "bed_voidage": eps,
        "plateau_pressure_drop_Pa": plateau,
        "plateau_pressure_drop_std_Pa": plateau_std,
        "bed_buoyant_weight_per_area_Pa": w_mesh,
        "bed_buoyant_weight_formula_Pa": w_formula,
        "u_mf_measured_m_s": u_mf,
        "u_mf_measured_95pct_m_s": u_95,
        "u_mf_ergun_m_s": u_e,
        "u_mf_wen_yu_m_s": u_wy,
        "fixed_bed_fit_dp_eq_aU_plus_bU2": {"a": fit[0], "b": fit[1]} if fit else None,
        "ergun_rel_error_below_umf": erg_err,
        "ergun_rel_bias_below_umf": erg_bias,
        "ergun_rel_error_below_umf_every_step": erg_err_raw,
        "inlet_velocity_max_m_s": float(umax),
        "time_span_s": [float(t[0]), float(t[-1])],
        "n_time_rows": int(t.size),
        "inertia_correction_max_Pa": float(np.max(np.abs(dp_inertia))),
        "wall_time_s": exe,
        "clock_time_s": clock,
        "dem_init_wall_time_s": bed.get("dem_init_wall_time_s"),
        "coupling": coupling,
        "pass": passes,
    }

    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "pressure_drop.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time_s", "U_inlet_m_s", "p_inlet_m2_s2", "p_outlet_m2_s2", "dp_raw_Pa",
                    "dp_inertia_Pa", "dp_Pa", "dp_ergun_Pa"])
        for row in zip(t, u, p_in, p_out, dp_raw, dp_inertia, dp, dp_erg):
            w.writerow(["%.6g" % row[0]] + ["%.8g" % x for x in row[1:]])
    with open(os.path.join(out_dir, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2)
    plot(os.path.join(out_dir, "pressure_drop.png"), u, dp, ub, db, eps, d, H, rho_f, mu, w_mesh,
         plateau, u_mf, u_e, u_wy)
    return summary


def plot(path, u, dp, ub, db, eps, d, H, rho_f, mu, w, plateau, u_mf, u_e, u_wy):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    k = 1e3  # m/s -> mm/s
    ax.plot(u * k, dp, color="0.75", lw=0.6, label="CFD-DEM, every time step")
    ax.plot(ub * k, db, "o", ms=4, color="C0", label="CFD-DEM, binned mean")
    ue = np.linspace(0.0, max(u.max(), 1e-9), 200)
    de = analytic.ergun_pressure_drop(ue, eps, d, H, rho_f, mu)
    keep = de <= 1.6 * w
    ax.plot(ue[keep] * k, de[keep], "--", color="C3", label="Ergun (eq 18), $\\varepsilon$ = %.3f, H = %.1f mm" % (eps, H * 1e3))
    ax.axhline(w, color="k", lw=1.2, label="bed buoyant weight / area = %.1f Pa" % w)
    if np.isfinite(plateau):
        ax.axhline(plateau, color="C0", lw=0.8, ls=":", label="measured plateau = %.1f Pa" % plateau)
    ax.axvline(u_e * k, color="C3", lw=0.8, ls=":", label="$u_{mf}$ Ergun = %.1f mm/s" % (u_e * k))
    ax.axvline(u_wy * k, color="C2", lw=0.8, ls="-.", label="$u_{mf}$ Wen-Yu = %.1f mm/s" % (u_wy * k))
    if u_mf is not None:
        ax.axvline(u_mf * k, color="C0", lw=1.0, label="$u_{mf}$ measured (knee) = %.1f mm/s" % (u_mf * k))
    ax.set_xlabel("superficial inlet velocity U (mm/s)")
    ax.set_ylabel("bed pressure drop $\\Delta p$ (Pa)")
    ax.set_title("Fluidised bed, d = %g mm: pressure drop vs inlet velocity" % (d * 1e3))
    ax.set_xlim(0, u.max() * k * 1.02)
    ax.set_ylim(0, 1.5 * max(w, np.nanmax(db) if db.size else w))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default=HERE, help="case folder (holding CFD/ and DEM/); default: this script's folder")
    ap.add_argument("--out", default=None, help="output folder (default CASE/results)")
    a = ap.parse_args()
    case = os.path.abspath(a.case)
    s = analyse(case, a.out or os.path.join(case, "results"))
    fmt = lambda x, f="%.4g": "n/a" if x is None else f % x  # noqa: E731
    print("postprocess.py: d = %g mm, N = %d, H = %.2f mm, eps = %.3f" % (s["particle_diameter_m"] * 1e3, s["particle_count"],
                                                                       s["bed_height_m"] * 1e3, s["bed_voidage"]))
    print("  plateau %.2f Pa vs buoyant weight %.2f Pa (rel. error %s)" % (s["plateau_pressure_drop_Pa"],
          s["bed_buoyant_weight_per_area_Pa"], fmt(s["pass"]["plateau_rel_error"])))
    print("  u_mf measured %s mm/s, Ergun %.2f mm/s, Wen-Yu %.2f mm/s" % (
        fmt(s["u_mf_measured_m_s"] * 1e3 if s["u_mf_measured_m_s"] else None), s["u_mf_ergun_m_s"] * 1e3,
        s["u_mf_wen_yu_m_s"] * 1e3))
    print("  Ergun mean relative deviation below 0.8 u_mf: %s" % fmt(s["ergun_rel_error_below_umf"]))
    print("  pass: %s" % ("yes" if s["pass"]["all"] else "NO"))


if __name__ == "__main__":
    main()
