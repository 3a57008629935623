"""Plot of wall time per coupling step against RMS deviation from the nominal solid fraction,
from the CSV written by the accuracy tool:  python3 plot.py voidage-accuracy.csv out.png"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

rows = list(csv.DictReader(open(sys.argv[1])))
fig, axes = plt.subplots(1, 2, figsize=(11, 5.2), sharey=False)
for ax, phi in zip(axes, ("0.3", "0.5")):
    for ratio, marker in (("1", "o"), ("2", "s"), ("3", "^")):
        sel = [r for r in rows if r["phi"] == phi and r["ratio"] == ratio]
        for kind, colour in (("centre", "tab:red"), ("divided", "tab:orange"), ("diffusion paper", "tab:blue"),
                             ("diffusion conservative", "tab:green")):
            pts = [r for r in sel if r["model"].startswith(kind)]
            if not pts:
                continue
            ax.scatter([float(r["time_us"]) for r in pts], [float(r["rms_nominal"]) for r in pts],
                       c=colour, marker=marker, s=28, alpha=0.8,
                       label=f"{kind}, d/h {ratio}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time per coupling step, us (Rust model alone)")
    ax.set_ylabel("RMS deviation from nominal solid fraction (interior cells)")
    ax.set_title(f"solid fraction {phi}")
    ax.grid(True, which="both", alpha=0.3)
handles, labels = axes[1].get_legend_handles_labels()
fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=7, frameon=False)
fig.tight_layout(rect=(0, 0.12, 1, 1))
fig.savefig(sys.argv[2], dpi=110)
