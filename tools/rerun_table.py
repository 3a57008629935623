#!/usr/bin/python3
"""Side-by-side key numbers of binarySegregation runs (results/summary.json of each run folder),
for comparing runs of two builds or two parameter sets:

    /usr/bin/python3 tools/rerun_table.py LABEL=RUN_DIR [LABEL=RUN_DIR ...]

RUN_DIR is a run folder of Allrun / Allrun-series (it has results/summary.json, written by the
tutorial's postprocess.py). Prints one Markdown table, a row per quantity and a column per run.
Runs nothing; the definitions are those of postprocess.py (docs/reproduction.md).
"""
import json
import sys
from pathlib import Path

# (row label, keys in summary.json, format)
ROWS = (
    ("simulated time, s", ("parameters", "end_time_s"), "%.2f"),
    ("fine particles", ("parameters", "fine_count_target"), "%d"),
    ("solver CPU time, s", ("wall_time", "solver_cpu_s"), "%.0f"),
    ("axis peak solid fraction at 0.5 s", ("peak_at_0.5s", "peak_axis_solid_fraction"), "%.3f"),
    ("... at z, m", ("peak_at_0.5s", "peak_axis_z_m"), "%.3f"),
    ("sigma_col peak", ("sigma_col", "peak"), "%.2f"),
    ("sigma_col plateau", ("sigma_col", "plateau"), "%.2f"),
    ("sigma_col rise, t/t_p", ("sigma_col", "t_rise_over_tp"), "%.1f"),
    ("sigma_col fall, t/t_p", ("sigma_col", "t_fall_over_tp"), "%.1f"),
    ("sigma_col mean, fine", ("sigma_col_mean", "fine"), "%.2f"),
    ("sigma_col mean, coarse", ("sigma_col_mean", "coarse"), "%.2f"),
    ("sigma_pf mean, fine", ("sigma_pf_mean", "fine"), "%.2f"),
    ("sigma_pf mean, coarse", ("sigma_pf_mean", "coarse"), "%.2f"),
    ("share of time sigma_pf fine > coarse", ("sigma_pf_fine_above_coarse_fraction_of_time",), "%.2f"),
    ("w/u0 mean, fine", ("w_over_u0_mean", "fine"), "%.3f"),
    ("w/u0 mean, coarse", ("w_over_u0_mean", "coarse"), "%.3f"),
    ("fine front ahead from, s", ("overtaking", "t_fine_front_ahead_s"), "%.2f"),
    ("fine centroid ahead from, s", ("overtaking", "t_fine_centroid_ahead_s"), "%.2f"),
    ("fine centroid lead at the end, m", ("overtaking", "fine_centroid_lead_at_end_m"), "%.3f"),
)


def lookup(summary, path):
    value = summary
    for key in path:
        if not isinstance(value, dict) or key not in value:
            return None
        value = value[key]
    return value


def main(args):
    if not args or any("=" not in a for a in args):
        sys.exit(__doc__)
    runs = []
    for arg in args:
        label, folder = arg.split("=", 1)
        path = Path(folder) / "results" / "summary.json"
        if not path.is_file():
            sys.exit(f"rerun_table.py: {path} not found (run postprocess.py in {folder} first)")
        runs.append((label, json.loads(path.read_text())))
    print("| quantity | " + " | ".join(label for label, _ in runs) + " |")
    print("|---|" + "---|" * len(runs))
    for name, key, spec in ROWS:
        cells = []
        for _, summary in runs:
            value = lookup(summary, key)
            cells.append("n/a" if value is None else spec % value)
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
