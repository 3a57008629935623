#!/usr/bin/python3
"""Fig 4b: minimum fluidisation velocity vs particle diameter, from the runs of Allrun-series.

    /usr/bin/python3 fig4b.py [RUN_DIR ...] [--out DIR]

RUN_DIR defaults to run/d* beside this script; each must hold results/summary.json (postprocess.py).
Writes OUT/umf_vs_d.csv, OUT/umf_vs_d.md and OUT/umf_vs_d.png (OUT = results/ beside this script).
The Ergun value of each run is at that run's measured bed voidage; the Wen-Yu curve is
Re_mf = sqrt(33.7^2 + 0.0408 Ar) - 33.7.
"""
import argparse
import csv
import glob
import importlib.util
import json
import os
import pathlib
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
    sys.exit("fig4b.py: cannot find tutorials/common/analytic.py; set REPO_ROOT")
import analytic  # noqa: E402


def rel(a, b):
    return None if a is None or b is None else (a - b) / b


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="*")
    ap.add_argument("--out", default=os.path.join(HERE, "results"))
    a = ap.parse_args()
    runs = a.runs or sorted(glob.glob(os.path.join(HERE, "run", "d*")))
    rows = []
    for r in runs:
        path = os.path.join(r, "results", "summary.json")
        if not os.path.isfile(path):
            print("fig4b.py: skipping %s (no results/summary.json)" % r)
            continue
        with open(path) as f:
            s = json.load(f)
        rows.append(s)
    if not rows:
        sys.exit("fig4b.py: no summary.json found in %s" % (" ".join(runs) or "run/d*"))
    rows.sort(key=lambda s: s["particle_diameter_m"])
    os.makedirs(a.out, exist_ok=True)

    table = []
    for s in rows:
        um, ue, uw = s["u_mf_measured_m_s"], s["u_mf_ergun_m_s"], s["u_mf_wen_yu_m_s"]
        table.append({
            "d_mm": s["particle_diameter_m"] * 1e3,
            "particles": s["particle_count"],
            "bed_height_mm": s["bed_height_m"] * 1e3,
            "voidage": s["bed_voidage"],
            "u_mf_measured_mm_s": um * 1e3 if um is not None else None,
            "u_mf_ergun_mm_s": ue * 1e3,
            "u_mf_wen_yu_mm_s": uw * 1e3,
            "rel_dev_vs_ergun": rel(um, ue),
            "rel_dev_vs_wen_yu": rel(um, uw),
            "plateau_over_weight": s["plateau_pressure_drop_Pa"] / s["bed_buoyant_weight_per_area_Pa"],
            "pass": bool(s["pass"]["all"]),
        })
    keys = list(table[0].keys())
    with open(os.path.join(a.out, "umf_vs_d.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        for t in table:
            w.writerow(["" if t[k] is None else ("%.6g" % t[k] if isinstance(t[k], float) else t[k]) for k in keys])

    def pct(x):
        return None if x is None else 100.0 * x

    def c(x, f):
        return "n/a" if x is None else f % x
    with open(os.path.join(a.out, "umf_vs_d.md"), "w") as f:
        f.write("# Minimum fluidisation velocity vs particle diameter (paper Fig 4b)\n\n")
        f.write("Water, rho_p = 2000 kg/m3, pipe D = 27.6 mm, bed about 15 mm. Ergun at each bed's measured voidage.\n\n")
        f.write("| d mm | N | H mm | voidage | u_mf measured mm/s | u_mf Ergun mm/s | u_mf Wen-Yu mm/s "
                "| vs Ergun | vs Wen-Yu | plateau / weight | pass |\n")
        f.write("|---|---|---|---|---|---|---|---|---|---|---|\n")
        for t in table:
            f.write("| %g | %d | %.2f | %.3f | %s | %.2f | %.2f | %s | %s | %.3f | %s |\n" % (
                t["d_mm"], t["particles"], t["bed_height_mm"], t["voidage"], c(t["u_mf_measured_mm_s"], "%.2f"),
                t["u_mf_ergun_mm_s"], t["u_mf_wen_yu_mm_s"], c(pct(t["rel_dev_vs_ergun"]), "%+.1f %%"),
                c(pct(t["rel_dev_vs_wen_yu"]), "%+.1f %%"), t["plateau_over_weight"], "yes" if t["pass"] else "NO"))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    dd = np.linspace(0.5e-3, 4.5e-3, 200)
    ax.plot(dd * 1e3, [analytic.u_mf_wen_yu(x) * 1e3 for x in dd], "-", color="C2", label="Wen-Yu correlation")
    for eps, ls in ((0.40, ":"), (0.45, "--")):
        ax.plot(dd * 1e3, [analytic.u_mf_ergun(eps, x) * 1e3 for x in dd], ls, color="C3", lw=0.9,
                label="Ergun = bed weight, $\\varepsilon$ = %.2f" % eps)
    dm = np.array([t["d_mm"] for t in table])
    ax.plot(dm, [t["u_mf_ergun_mm_s"] for t in table], "s", mfc="none", color="C3", ms=8,
            label="Ergun at each bed's measured voidage")
    meas = [(t["d_mm"], t["u_mf_measured_mm_s"]) for t in table if t["u_mf_measured_mm_s"] is not None]
    if meas:
        ax.plot([m[0] for m in meas], [m[1] for m in meas], "o", color="C0", ms=7, label="CFD-DEM (knee of $\\Delta p$(U))")
    ax.set_xlabel("particle diameter d (mm)")
    ax.set_ylabel("minimum fluidisation velocity $u_{mf}$ (mm/s)")
    ax.set_title("Minimum fluidisation velocity vs particle diameter")
    ax.set_xlim(0.5, 4.5)
    ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "umf_vs_d.png"), dpi=130)
    plt.close(fig)
    print("fig4b.py: %d runs -> %s/umf_vs_d.{csv,md,png}" % (len(table), a.out))
    with open(os.path.join(a.out, "umf_vs_d.md")) as f:
        sys.stdout.write(f.read())


if __name__ == "__main__":
    main()
