#!/usr/bin/python3
"""Overlay the pressure-drop curves of two or more fluidised-bed runs (a new user's first model
comparison, README "Compare two models").

    /usr/bin/python3 tools/compare_runs.py RUN_DIR RUN_DIR [...] [--out FILE.png]

Each RUN_DIR is a fluidisedBed run folder whose Allrun finished (it holds results/pressure_drop.csv
and results/summary.json, written by the tutorial's postprocess.py). The label of each curve is
the folder name plus the voidFractionModel and interpolationModel read from its
CFD/constant/couplingProperties. Prints a Markdown table (plateau pressure drop against the
bed's buoyant weight, u_mf against Ergun, the Ergun error below u_mf, wall time) and writes the
plot (default: comparison.png beside the first run folder).
"""
import argparse
import csv
import json
import re
import sys
from pathlib import Path


def keyword(text, key):
    match = re.search(rf"^\s*{key}\s+(\w+)\s*;", text, re.M)
    return match.group(1) if match else "?"


def load(run):
    run = Path(run)
    results = run / "results"
    if not (results / "pressure_drop.csv").is_file():
        sys.exit(f"compare_runs.py: {results / 'pressure_drop.csv'} is missing: "
                 f"run {run / 'Allrun'} first (it writes results/ at its end)")
    with open(results / "pressure_drop.csv") as f:
        rows = list(csv.DictReader(f))
    summary = json.loads((results / "summary.json").read_text())
    props = (run / "CFD" / "constant" / "couplingProperties").read_text()
    label = f"{run.name}: {keyword(props, 'voidFractionModel')} + {keyword(props, 'interpolationModel')}"
    return {
        "label": label,
        "u": [float(r["U_inlet_m_s"]) * 1e3 for r in rows],
        "dp": [float(r["dp_Pa"]) for r in rows],
        "ergun": [float(r["dp_ergun_Pa"]) for r in rows],
        "summary": summary,
    }


def table(runs):
    lines = ["| run | plateau dp / buoyant weight | u_mf mm/s (Ergun) | Ergun error below u_mf | wall s |",
             "|---|---|---|---|---|"]
    for r in runs:
        s = r["summary"]
        ratio = s["plateau_pressure_drop_Pa"] / s["bed_buoyant_weight_per_area_Pa"]
        lines.append(
            f"| {r['label']} | {ratio:.3f} | {1e3 * s['u_mf_measured_m_s']:.2f} "
            f"({1e3 * s['u_mf_ergun_m_s']:.2f}) | {100 * s['ergun_rel_error_below_umf']:.1f} % "
            f"| {s['wall_time_s']:.0f} |")
    return "\n".join(lines)


def plot(runs, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for r in runs:
        ax.plot(r["u"], r["dp"], lw=1, label=r["label"])
    first = runs[0]
    ax.plot(first["u"], first["ergun"], "k--", lw=1, label=f"Ergun at {first['label'].split(':')[0]}'s bed voidage")
    weight = first["summary"]["bed_buoyant_weight_per_area_Pa"]
    ax.axhline(weight, color="grey", lw=1, ls=":", label="bed buoyant weight per area")
    ax.set_ylim(0, 1.6 * weight)
    ax.set_xlabel("superficial inlet velocity U (mm/s)")
    ax.set_ylabel("bed pressure drop (Pa)")
    ax.set_title("Fluidised bed: pressure drop against inlet velocity")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", help="fluidisedBed run folders")
    parser.add_argument("--out", help="PNG to write (default: comparison.png beside the first run)")
    args = parser.parse_args()
    if len(args.runs) < 2:
        parser.error("give at least two run folders to compare")
    runs = [load(r) for r in args.runs]
    out = Path(args.out) if args.out else Path(args.runs[0]).resolve().parent / "comparison.png"
    plot(runs, out)
    print(table(runs))
    print(f"\ncompare_runs.py: wrote {out}")


if __name__ == "__main__":
    main()
