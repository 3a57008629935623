#!/usr/bin/python3
"""Post-processing of the settling-sphere case: terminal velocity vs Schiller-Naumann.

    /usr/bin/python3 postprocess.py [--case DIR] [--out DIR] [--plateau-from T]

Reads DIR/DEM/post/velocity.txt (fix print: time_s z_m vz_m_s fz_N, one line per coupling step;
a restarted run that appended to it is handled: rows are sorted by time, later duplicates win),
DIR/DEM/parameters.lmp (d, rhop, dx), DIR/CFD/constant/transportProperties (nu, rho) and
DIR/CFD/log.cfdDemPisoFoam (last ExecutionTime). Writes DIR/results/summary.json,
velocity.png and velocity.csv.

Measured terminal velocity: mean settling speed (-vz) over the plateau window, from
max(T_end/2, 8 t_relax) to the end (t_relax = v_t / ((1 - rho_f/rho_p) g) ~ 0.04 s), or from
--plateau-from T. Reference values:
  * Schiller-Naumann in an unbounded fluid (alpha_f = 1),
  * the same with the Wen-Yu voidage correction (drag x alpha_f^-1.65, Re = alpha_f v d / nu) at
    the PCM fluid fraction of the host cell, alpha_f = 1 - V_p / V_cell: what a PCM solver
    with this drag law should give if the host-cell fluid stayed at rest.
"""
import argparse
import csv
import importlib.util
import json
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


def last_execution_time(log_path):
    exe = None
    if os.path.isfile(log_path):
        with open(log_path, errors="replace") as f:
            for line in f:
                m = re.search(r"ExecutionTime\s*=\s*([0-9.eE+-]+)\s*s", line)
                if m:
                    exe = float(m.group(1))
    return exe


def read_velocity(path):
    rows = {}
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            parts = line.split()
            try:
                vals = [float(x) for x in parts[:4]]
            except ValueError:
                continue
            if len(vals) >= 3:
                rows[round(vals[0], 9)] = vals + [float("nan")] * (4 - len(vals))
    if len(rows) < 10:
        sys.exit("postprocess.py: fewer than 10 rows in %s" % path)
    data = np.array([rows[k] for k in sorted(rows)])
    return data[:, 0], data[:, 1], data[:, 2], data[:, 3]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default=HERE)
    ap.add_argument("--out", default=None)
    ap.add_argument("--plateau-from", type=float, default=None, help="start of the plateau window, s")
    a = ap.parse_args()
    case = os.path.abspath(a.case)
    out = a.out or os.path.join(case, "results")

    lmp = read_lmp_variables(os.path.join(case, "DEM", "parameters.lmp"))
    tp = os.path.join(case, "CFD", "constant", "transportProperties")
    nu, rho_f = read_foam_scalar(tp, "nu"), read_foam_scalar(tp, "rho")
    mu = nu * rho_f
    d, rho_p, dx = lmp["d"], lmp["rhop"], lmp["dx"]
    t, z, vz, fz = read_velocity(os.path.join(case, "DEM", "post", "velocity.txt"))
    speed = -vz

    v_sn = analytic.terminal_velocity(d, rho_p, rho_f, mu, G, alpha_f=1.0)
    v_cell = dx ** 3
    alpha_pcm = analytic.pcm_fluid_fraction(d, v_cell)
    # above d/dx = 1.24 one sphere does not fit in its cell (alpha_pcm <= 0): no Wen-Yu/PCM value
    v_wy = v_wy_265 = None
    if alpha_pcm > 0:
        v_wy = analytic.terminal_velocity(d, rho_p, rho_f, mu, G, alpha_f=alpha_pcm)
        v_wy_265 = analytic.terminal_velocity(d, rho_p, rho_f, mu, G, alpha_f=alpha_pcm, exponent=2.65)
    t_relax = analytic.relaxation_time_settling(d, rho_p, rho_f, mu, G)
    t0 = a.plateau_from if a.plateau_from is not None else max(0.5 * t[-1], 8.0 * t_relax)
    win = t >= t0
    if win.sum() < 5:
        sys.exit("postprocess.py: plateau window t >= %g s holds fewer than 5 rows (run too short?)" % t0)
    v_meas = float(np.mean(speed[win]))
    v_std = float(np.std(speed[win]))
    reach = np.nonzero(speed >= 0.95 * v_meas)[0]
    t95 = float(t[reach[0]]) if reach.size else None
    err_sn = (v_meas - v_sn) / v_sn
    err_wy = None if v_wy is None else (v_meas - v_wy) / v_wy

    summary = {
        "case": "settlingSphere",
        "particle_diameter_m": d,
        "particle_density_kg_m3": rho_p,
        "fluid_density_kg_m3": rho_f,
        "fluid_viscosity_Pa_s": mu,
        "cell_size_m": dx,
        "d_over_dx": d / dx,
        "pcm_fluid_fraction_host_cell": alpha_pcm,
        "terminal_velocity_measured_m_s": v_meas,
        "terminal_velocity_measured_std_m_s": v_std,
        "plateau_window_s": [float(t0), float(t[-1])],
        "time_to_95pct_s": t95,
        "terminal_velocity_schiller_naumann_m_s": v_sn,
        "rel_error_vs_schiller_naumann": err_sn,
        "terminal_velocity_wen_yu_pcm_m_s": v_wy,
        "rel_error_vs_wen_yu_pcm": err_wy,
        "wen_yu_exponent": analytic.WEN_YU_EXPONENT,
        "terminal_velocity_wen_yu_pcm_exponent_2p65_m_s": v_wy_265,
        "reynolds_number_measured": rho_f * v_meas * d / mu,
        "relaxation_time_s": t_relax,
        "fall_distance_m": float(z[0] - z[-1]),
        "final_height_m": float(z[-1]),
        "wall_time_s": last_execution_time(os.path.join(case, "CFD", "log.cfdDemPisoFoam")),
    }
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2)
    with open(os.path.join(out, "velocity.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time_s", "z_m", "vz_m_s", "fz_N"])
        for row in zip(t, z, vz, fz):
            w.writerow(["%.6g" % row[0]] + ["%.8g" % x for x in row[1:]])

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    ax.plot(t, speed * 1e3, color="C0", lw=1.0, label="CFD-DEM settling speed $-v_z$")
    ax.axhline(v_sn * 1e3, color="k", ls="--", label="Schiller-Naumann, $\\alpha_f$ = 1: %.1f mm/s" % (v_sn * 1e3))
    if v_wy is not None:
        ax.axhline(v_wy * 1e3, color="C3", ls=":", label="Wen-Yu at PCM $\\alpha_f$ = %.4f: %.1f mm/s" % (alpha_pcm, v_wy * 1e3))
    ax.axhline(v_meas * 1e3, color="C0", ls="-.", lw=0.8, label="measured plateau: %.1f mm/s (%+.1f %%)" % (v_meas * 1e3, 100 * err_sn))
    ax.axvspan(t0, t[-1], color="C0", alpha=0.08, label="plateau window")
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("settling speed $-v_z$ (mm/s)")
    ax.set_title("Settling sphere d = %g mm, $\\rho_p$ = %g kg/m$^3$, d/dx = %.2f" % (d * 1e3, rho_p, d / dx))
    ax.set_xlim(0, t[-1])
    ax.set_ylim(0, 1.3 * max(v_sn, np.nanmax(speed)) * 1e3)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "velocity.png"), dpi=130)
    plt.close(fig)
    wy = ("no Wen-Yu/PCM value (PCM alpha %.3f <= 0)" % alpha_pcm if v_wy is None else
          "Wen-Yu at PCM alpha %.4f: %.2f mm/s (%+.1f %%)" % (alpha_pcm, v_wy * 1e3, 100 * err_wy))
    print("postprocess.py: terminal velocity %.2f mm/s (std %.2f), Schiller-Naumann %.2f mm/s (%+.1f %%), %s"
          % (v_meas * 1e3, v_std * 1e3, v_sn * 1e3, 100 * err_sn, wy))


if __name__ == "__main__":
    main()
