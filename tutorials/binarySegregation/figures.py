#!/usr/bin/python3
"""The paper's Fig 6-12 from the runs of Allrun-series, as PNG, plus a table of the findings.

    /usr/bin/python3 figures.py [RUN_DIR ...] [--out DIR]

RUN_DIR: run folders (default: every run/*/ holding diagnostics); each is classified by its
case.json (u0, d_f, voidage model, full or CI size). Runs of one size are compared (the full
runs if there are any, else the CI runs). The base case is u0 = 1 m/s, d_f = 5 mm with the
diffusion voidage (with centre if no diffusion run exists); the same case with the other model
is drawn next to it where it exists. Writes into DIR (default results/figures/ of this tutorial):
    fig06_snapshots.png            base case: particles coloured by class at 10 times
    fig06_axial_distribution.png   base case: solid fraction of each class along the pipe
    fig07_profiles.png             on-axis solid fraction at t = 0.25 ... 3 s (base; other model beside)
    fig08_forces.png               sigma_col and sigma_pf (fine, coarse) vs t/t_p (base; other model beside)
    fig09_sigma_col_u0.png         sigma_col vs t/t_p for u0 = 1, 1.5, 2 m/s (d_f = 5 mm)
    fig10_velocity_u0.png          time-averaged w_p / u0 of each class vs u0
    fig11_sigma_col_df.png         sigma_col vs t/t_p for d_f = 2, 3, 4, 5 mm (u0 = 1 m/s)
    fig12_sigma_pf_df.png          sigma_pf of the fines vs t/t_p for d_f = 2, 3, 4, 5 mm
    findings.md, findings.json     the numbers behind each finding, one row per run
t_p = sqrt(2 s^2 d / ((s - 1) g)) with d = d_c = 10 mm (0.0903 s) on every time axis; curves are
moving averages over 0.05 s. Runs whose results/summary.json is missing are post-processed first.
"""
import argparse
import glob
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import postprocess as pp  # noqa: E402


def load(run):
    case = os.path.abspath(run)
    p = pp.read_case(case)
    diag = pp.read_segmented_csv(os.path.join(case, "CFD"), "diagnostics.csv")
    if diag is None:
        return None
    summ_path = os.path.join(case, "results", "summary.json")
    if not os.path.isfile(summ_path):
        pp.analyse(case, os.path.join(case, "results"))
    with open(summ_path) as f:
        summary = json.load(f)
    dt = float(np.median(np.diff(diag["time"]))) if diag["time"].size > 1 else p["cfd_dt_s"]
    n = max(1, int(round(pp.SMOOTH_WINDOW_S / dt)))
    smooth = {k: pp.moving_average(v, n) for k, v in diag.items() if k != "time"}
    return {"dir": case, "name": os.path.basename(case), "p": p, "diag": diag, "smooth": smooth,
            "summary": summary, "profiles": pp.read_profiles(os.path.join(case, "CFD"))}


def find(runs, u0=None, df=None, voidage=None):
    out = []
    for r in runs:
        p = r["p"]
        if u0 is not None and abs(p["u0_m_s"] - u0) > 1e-9:
            continue
        if df is not None and abs(p["fine_diameter_m"] * 1e3 - df) > 1e-9:
            continue
        if voidage is not None and p["voidage_model"] != voidage:
            continue
        out.append(r)
    return out


def tau(r):
    return r["diag"]["time"] / r["p"]["t_p_coarse_s"]


def shade_startup(ax):
    ax.axvspan(0, pp.IGNORE_TP, color="0.92", zorder=0)


def fig_forces(plt, runs_pair, path):
    fig, axes = plt.subplots(1, len(runs_pair), figsize=(7.5 * len(runs_pair), 4.8), squeeze=False)
    for ax, r in zip(axes[0], runs_pair):
        t = tau(r)
        sm = r["smooth"]
        ax.plot(t, sm["sigmaCol_all"], color="C3", lw=1.6, label="$\\sigma_{col}$, all particles")
        ax.plot(t, sm["sigmaCol_0"], color="C3", lw=0.9, ls="--", label="$\\sigma_{col}$, fine")
        ax.plot(t, sm["sigmaCol_1"], color="C3", lw=0.9, ls=":", label="$\\sigma_{col}$, coarse")
        if "sigmaColDem_all" in sm:
            ax.plot(t, sm["sigmaColDem_all"], color="C2", lw=1.6, label="$\\sigma_{col}$, all, DEM-step |f$_c$|")
        ax.plot(t, sm["sigmaPf_0"], color="C0", lw=1.4, label="$\\sigma_{pf}$, fine")
        ax.plot(t, sm["sigmaPf_1"], color="C1", lw=1.4, label="$\\sigma_{pf}$, coarse")
        shade_startup(ax)
        after = t >= pp.IGNORE_TP
        top = max(np.percentile(sm[k][after], 99.5) for k in ("sigmaCol_all", "sigmaPf_0", "sigmaPf_1")) \
            if after.any() else 2.0
        ax.set_ylim(0, 1.25 * top)
        ax.set_xlim(0, t[-1])
        ax.set_xlabel("$t/t_p$ ($t_p$ = %.4f s with d = d$_c$)" % r["p"]["t_p_coarse_s"])
        ax.set_ylabel("mean force / mean buoyant weight (-)")
        ax.set_title("%s voidage" % r["p"]["voidage_model"])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    fig.suptitle("Fig 8: collision force $\\sigma_{col}$ (eq 22) and fluid force $\\sigma_{pf}$ (eq 21), "
                 "u0 = 1 m/s, d_f = 5 mm, d_c = 10 mm (grey: start-up, t/t_p < 2)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fig_profiles(plt, runs_pair, path):
    fig, axes = plt.subplots(len(runs_pair), 1, figsize=(11, 4.2 * len(runs_pair)), squeeze=False, sharex=True)
    cmap = plt.get_cmap("viridis")
    for ax, r in zip(axes[:, 0], runs_pair):
        prof = r["profiles"]
        n = len(prof)
        for i, (t, pr) in enumerate(prof.items()):
            ax.plot(pr["z"], pr["solidFractionAxis"], color=cmap(i / max(1, n - 1)), lw=1.1, label="%g s" % t)
        ax.set_ylabel("solid fraction on the axis (-)")
        ax.set_title("%s voidage (cells whose centre is within 10 mm of the axis; 10 mm bins)" % r["p"]["voidage_model"])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=6, title="t", title_fontsize=7, loc="upper right")
        ax.set_xlim(0, r["p"]["pipe_length_m"])
    axes[-1, 0].set_xlabel("z (m)")
    fig.suptitle("Fig 7: axial solid-fraction profiles on the pipe axis, u0 = 1 m/s, d_f = 5 mm")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fig_family(plt, runs, key, label_fn, title, ylabel, path):
    fig, ax = plt.subplots(figsize=(8.5, 5))
    top = 0.0
    t_end = max(r["diag"]["time"][-1] for r in runs)
    for i, r in enumerate(runs):
        t = tau(r)
        y = r["smooth"][key]
        label = label_fn(r)
        if r["diag"]["time"][-1] < 0.99 * t_end:
            label += " (run to %g s only)" % r["diag"]["time"][-1]
        ax.plot(t, y, color="C%d" % i, lw=1.4, label=label)
        dem = key.replace("sigmaCol_", "sigmaColDem_")
        if key.startswith("sigmaCol_") and dem in r["smooth"]:
            # the same measure with |f_c| sampled at every DEM step (newer runs only)
            ax.plot(t, r["smooth"][dem], color="C%d" % i, lw=1.0, ls="--",
                    label=label + ", DEM-step |f$_c$|")
        after = t >= pp.IGNORE_TP
        if after.any():
            top = max(top, float(np.percentile(y[after], 99.5)))
    shade_startup(ax)
    ax.set_ylim(0, 1.25 * top if top > 0 else None)
    ax.set_xlim(0, max(tau(r)[-1] for r in runs))
    ax.set_xlabel("$t/t_p$ ($t_p$ = %.4f s with d = d$_c$)" % runs[0]["p"]["t_p_coarse_s"])
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fig_velocity(plt, runs, path):
    fig, ax = plt.subplots(figsize=(7, 4.8))
    u = [r["p"]["u0_m_s"] for r in runs]
    for k, c, col in (("fine", "fine (d_f = 5 mm)", "C0"), ("coarse", "coarse (d_c = 10 mm)", "C1")):
        w = [r["summary"]["w_over_u0_mean"][k] for r in runs]
        ax.plot(u, w, marker="o", color=col, label=c)
    ax.axhline(1.0, color="k", lw=0.8, ls="--", label="$w_p = u_0$")
    ax.set_xlabel("inlet velocity $u_0$ (m/s)")
    ax.set_ylabel("time-averaged axial particle velocity / $u_0$ (-)")
    ax.set_title("Fig 10: time-averaged particle velocity over $u_0$\n"
                 "(t/t_p >= 2 until the first particle leaves; %s voidage)" % runs[0]["p"]["voidage_model"])
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def findings_table(runs):
    rows = []
    for r in runs:
        s, p = r["summary"], r["p"]
        hp = s.get("sigma_col") or {}
        pk = s.get("peak_at_0.5s") or {}
        wt = s.get("wall_time", {})
        prof = s.get("profiles", {})
        rows.append({
            "run": r["name"], "u0_m_s": p["u0_m_s"], "fine_diameter_mm": p["fine_diameter_m"] * 1e3,
            "voidage": p["voidage_model"], "size": p["size"],
            "particles": s["conservation"]["particles_initial"],
            "peak_axis_solid_fraction_0.5s": pk.get("peak_axis_solid_fraction"),
            "peak_axis_z_0.5s_m": pk.get("peak_axis_z_m"),
            "peak_section_solid_fraction_0.5s": pk.get("peak_section_solid_fraction"),
            "axis_peaks_2.5s": len(prof.get("2.5", {}).get("axis_peaks", [])) if "2.5" in prof else None,
            "sigma_col_rise_t_over_tp": hp.get("t_rise_over_tp"),
            "sigma_col_fall_t_over_tp": hp.get("t_fall_over_tp"),
            "sigma_col_plateau": hp.get("plateau"),
            "sigma_col_rise_incl_startup_t_over_tp": (s.get("sigma_col_including_startup") or {}).get("t_rise_over_tp"),
            "sigma_col_fall_incl_startup_t_over_tp": (s.get("sigma_col_including_startup") or {}).get("t_fall_over_tp"),
            "sigma_col_mean": s.get("sigma_col_mean_all"),
            "sigma_pf_fine_mean": s["sigma_pf_mean"]["fine"],
            "sigma_pf_coarse_mean": s["sigma_pf_mean"]["coarse"],
            "sigma_pf_fine_above_coarse_fraction": s.get("sigma_pf_fine_above_coarse_fraction_of_time"),
            "w_over_u0_fine": s["w_over_u0_mean"]["fine"],
            "w_over_u0_coarse": s["w_over_u0_mean"]["coarse"],
            "t_fine_front_ahead_s": s["overtaking"]["t_fine_front_ahead_s"],
            "t_fine_p95_ahead_s": s["overtaking"].get("t_fine_p95_ahead_s"),
            "t_fine_centroid_ahead_s": s["overtaking"].get("t_fine_centroid_ahead_s"),
            "first_particle_leaves_s": s.get("first_particle_leaves_s"),
            "solver_wall_time_s": wt.get("solver_elapsed_s") or wt.get("clock_time_s"),
            "ranks": wt.get("ranks"),
            "peak_memory_MB_per_process": wt.get("peak_memory_MB_per_process"),
        })
    return rows


def write_findings(rows, out):
    with open(os.path.join(out, "findings.json"), "w") as f:
        json.dump(rows, f, indent=2)
    cols = [("run", "run", "%s"), ("particles", "N", "%d"),
            ("peak_axis_solid_fraction_0.5s", "peak phi axis 0.5 s", "%.3f"),
            ("peak_axis_z_0.5s_m", "at z m", "%.3f"),
            ("axis_peaks_2.5s", "peaks 2.5 s", "%d"),
            ("sigma_col_rise_incl_startup_t_over_tp", "sigma_col rise t/t_p (incl. start-up)", "%.1f"),
            ("sigma_col_rise_t_over_tp", "rise t/t_p (t/t_p >= 2)", "%.1f"),
            ("sigma_col_fall_t_over_tp", "fall t/t_p", "%.1f"),
            ("sigma_col_plateau", "plateau", "%.2f"),
            ("sigma_pf_fine_mean", "sigma_pf fine", "%.2f"),
            ("sigma_pf_coarse_mean", "sigma_pf coarse", "%.2f"),
            ("w_over_u0_fine", "w/u0 fine", "%.3f"),
            ("w_over_u0_coarse", "w/u0 coarse", "%.3f"),
            ("t_fine_front_ahead_s", "fine front ahead s", "%.2f"),
            ("t_fine_centroid_ahead_s", "fine centroid ahead s", "%.2f"),
            ("solver_wall_time_s", "wall s", "%.0f"),
            ("peak_memory_MB_per_process", "MB", "%.0f")]
    lines = ["| " + " | ".join(c[1] for c in cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        cells = []
        for key, _, spec in cols:
            v = r.get(key)
            cells.append("n/a" if v is None else (spec % v))
        lines.append("| " + " | ".join(cells) + " |")
    with open(os.path.join(out, "findings.md"), "w") as f:
        f.write("Generated by tutorials/binarySegregation/figures.py; t_p with d = d_c = 10 mm "
                "(0.0903 s); averages over t/t_p >= 2.\n\n" + "\n".join(lines) + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="*")
    ap.add_argument("--out", default=os.path.join(HERE, "results", "figures"))
    a = ap.parse_args()
    dirs = a.runs or sorted(d for d in glob.glob(os.path.join(HERE, "run", "*")) if os.path.isdir(d))
    runs = [r for r in (load(d) for d in dirs) if r is not None]
    if not runs:
        sys.exit("figures.py: no run with diagnostics among %s" % dirs)
    sizes = {r["p"]["size"] for r in runs}
    size = "full" if "full" in sizes else "ci"
    runs = [r for r in runs if r["p"]["size"] == size]
    os.makedirs(a.out, exist_ok=True)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    model = "diffusion" if find(runs, voidage="diffusion") else "centre"
    other = "centre" if model == "diffusion" else "diffusion"
    made = []
    base = find(runs, 1.0, 5.0, model)
    if base:
        b = base[0]
        pair = [b] + find(runs, 1.0, 5.0, other)[:1]
        title = pp.label_of(b["p"])
        files = pp.dump_files(b["dir"])
        if files:
            pp.snapshots_figure(plt, files, b["p"], title, os.path.join(a.out, "fig06_snapshots.png"))
            pp.axial_distribution_figure(plt, files, b["p"], title, os.path.join(a.out, "fig06_axial_distribution.png"))
            made += ["fig06_snapshots.png", "fig06_axial_distribution.png"]
        if any(r["profiles"] for r in pair):
            fig_profiles(plt, [r for r in pair if r["profiles"]], os.path.join(a.out, "fig07_profiles.png"))
            made.append("fig07_profiles.png")
        fig_forces(plt, pair, os.path.join(a.out, "fig08_forces.png"))
        made.append("fig08_forces.png")
    by_u0 = sorted(find(runs, df=5.0, voidage=model), key=lambda r: r["p"]["u0_m_s"])
    if len(by_u0) >= 2:
        fig_family(plt, by_u0, "sigmaCol_all", lambda r: "u0 = %g m/s" % r["p"]["u0_m_s"],
                   "Fig 9: collision force for three inlet velocities (d_f = 5 mm, %s voidage)" % model,
                   "$\\sigma_{col}$, all particles (-)", os.path.join(a.out, "fig09_sigma_col_u0.png"))
        fig_velocity(plt, by_u0, os.path.join(a.out, "fig10_velocity_u0.png"))
        made += ["fig09_sigma_col_u0.png", "fig10_velocity_u0.png"]
    by_df = sorted(find(runs, u0=1.0, voidage=model), key=lambda r: r["p"]["fine_diameter_m"])
    if len(by_df) >= 2:
        fig_family(plt, by_df, "sigmaCol_all", lambda r: "d_f = %g mm" % (r["p"]["fine_diameter_m"] * 1e3),
                   "Fig 11: collision force for four fine diameters (u0 = 1 m/s, %s voidage)" % model,
                   "$\\sigma_{col}$, all particles (-)", os.path.join(a.out, "fig11_sigma_col_df.png"))
        fig_family(plt, by_df, "sigmaPf_0", lambda r: "d_f = %g mm" % (r["p"]["fine_diameter_m"] * 1e3),
                   "Fig 12: fluid force on the fines for four fine diameters (u0 = 1 m/s, %s voidage)" % model,
                   "$\\sigma_{pf}$, fine particles (-)", os.path.join(a.out, "fig12_sigma_pf_df.png"))
        made += ["fig11_sigma_col_df.png", "fig12_sigma_pf_df.png"]
    rows = findings_table(sorted(runs, key=lambda r: r["name"]))
    write_findings(rows, a.out)
    print("figures.py: %d %s runs -> %s: %s, findings.md, findings.json" % (len(runs), size, a.out, ", ".join(made)))
    missing = [f for f in ("fig06_snapshots.png", "fig07_profiles.png", "fig08_forces.png", "fig09_sigma_col_u0.png",
                           "fig10_velocity_u0.png", "fig11_sigma_col_df.png", "fig12_sigma_pf_df.png") if f not in made]
    if missing:
        print("figures.py: not made (runs missing): %s" % ", ".join(missing))


if __name__ == "__main__":
    main()
