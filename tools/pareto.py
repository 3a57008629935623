#!/usr/bin/python3
"""Run time against error of the voidage models and their settings: a Pareto table and plot
(issue 5, item 4).

    tools/pareto.py [--no-bed] [--keep DIR] [--json FILE] [--replot FILE]
                    [--out docs/pareto.md] [--png docs/pareto.png]

1. Settling sphere at d/dx = 2 (the case of tools/sphere_comparison.py: d = 2 mm, rho_p 1500,
   nu 2e-6, box 20 d wide; error = terminal velocity against Schiller-Naumann): `centre` and
   `divided` (+ cellValue), and `diffusion` (conservative form, smoothExchange yes) with
   bandwidth 1, 1.5, 2, 3 x diffusionSteps 1 (the minimum: the stability limit decides) and 20 x
   interpolation cellValue and sizeWeighted; plus `diffusion` with the code's earlier defaults
   (bandwidth 1.5, form paper, smoothExchange no; the defaults are now the recommended settings)
   and the recommended settings without smoothExchange, both + sizeWeighted.
2. Fluidised bed, tutorials/fluidisedBed --short, d = 2 mm (d/dx = 0.57): centre, divided and
   diffusion as in tools/compare_voidage.py (its run_case); error = |u_mf - u_mf,Ergun| / u_mf,Ergun
   as reported by the tutorial's postprocess.py (`pass.umf_rel_error`). --no-bed skips it.

Run time = the solver process's wall time (s, 2 shared cores, solver under nice 5). A point is on
the Pareto front when no other point of its case has both a smaller-or-equal run time and a
smaller-or-equal |error| (one of them strictly smaller). --replot FILE re-draws the table and the
plot from a --json file of an earlier run, without running anything.
"""
import argparse
import importlib.util
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


sc = load("sphere_comparison")
DDX = 2.0
RECOMMENDED = dict(sc.DIFFUSION)


RECOMMENDED_LABEL = "diffusion b 1.5, steps 1, sizeWeighted"
DEFAULTS_LABEL = "diffusion earlier defaults (b 1.5, paper, no smoothExchange), sizeWeighted"
MARKED = {RECOMMENDED_LABEL: "recommended in docs/models.md (tools/sphere_comparison.py)",
          DEFAULTS_LABEL: "the code's defaults until 17 Dec"}


def sphere_variants():
    """(label, family, voidage, props, interpolation)"""
    out = [("centre + cellValue", "centre", "centre", {"alphaMin": 0.3}, "cellValue"),
           ("divided + cellValue", "divided", "divided", {"alphaMin": 0.3}, "cellValue")]
    for b in (1, 1.5, 2, 3):
        for steps in (1, 20):
            for interp in ("cellValue", "sizeWeighted"):
                props = dict(RECOMMENDED, bandwidth=b, diffusionSteps=steps)
                out.append((f"diffusion b {b:g}, steps {steps}, {interp}", f"diffusion {interp}", "diffusion",
                            props, interp))
    out.append((DEFAULTS_LABEL, "diffusion other",
                "diffusion", {"alphaMin": 0.3, "form": "paper", "smoothExchange": "no"}, "sizeWeighted"))
    out.append(("diffusion recommended without smoothExchange, sizeWeighted", "diffusion other", "diffusion",
                dict(RECOMMENDED, smoothExchange="no"), "sizeWeighted"))
    return out


def run_spheres(work):
    base = sc.Base(work)
    rows = []
    for i, (label, family, voidage, props, interp) in enumerate(sphere_variants()):
        r = sc.run_case(work, base, DDX, f"p{i:02d}", voidage, props, interp)
        row = {"case": "sphere", "label": label, "family": family, "wall_s": r["wall_s"],
               "status": r["status"], "steps": r.get("steps")}
        if r["status"] == "completed":
            row.update(error=r["error"], v_t=r["v_t"], drift=r["drift"])
        rows.append(row)
        print(f"sphere {label}: {row.get('error')} {row['wall_s']:.1f} s", file=sys.stderr, flush=True)
    return rows


def run_beds(work):
    cv = load("compare_voidage")
    os.nice(5)   # compare_voidage.run_case starts the solver itself: let it inherit nice 5
    rows = []
    for model in cv.MODELS:
        folder = Path(work) / f"bed-{model}"
        try:
            summary, wall = cv.run_case(str(folder), 2, model)
        except Exception as e:  # noqa: BLE001 - one failed run is one row
            rows.append({"case": "bed", "label": model, "family": model, "status": f"failed: {e}"[:200]})
            continue
        p = summary["pass"]
        rows.append(with_bed_error({"case": "bed", "label": f"{model} + {cv.MODELS[model][2]}", "family": model,
                                    "wall_s": wall, "status": "completed", "u_mf": summary["u_mf_measured_m_s"],
                                    "u_mf_ergun": summary["u_mf_ergun_m_s"],
                                    "plateau_error": p["plateau_rel_error"]}))
        print(f"bed {model}: {p['umf_rel_error']} {wall:.1f} s", file=sys.stderr, flush=True)
    return rows


def with_bed_error(row):
    """Signed u_mf error (u_mf - u_mf,Ergun) / u_mf,Ergun; postprocess.py reports its modulus."""
    if row.get("u_mf") is not None:
        row["error"] = (row["u_mf"] - row["u_mf_ergun"]) / row["u_mf_ergun"]
    return row


def mark_front(rows):
    for case in {r["case"] for r in rows}:
        pts = [r for r in rows if r["case"] == case and r.get("status") == "completed"]
        for r in pts:
            e, w = abs(r["error"]), r["wall_s"]
            twin = next((o for o in pts if o is not r and o["error"] == r["error"]), None)
            r["same_as"] = twin["label"] if twin is not None and pts.index(twin) < pts.index(r) else None
            r["front"] = not any(abs(o["error"]) <= e and o["wall_s"] <= w and (abs(o["error"]) < e or o["wall_s"] < w)
                                 for o in pts if o is not r)


def markdown(rows, command, when):
    title = {"sphere": f"Settling sphere, d/dx = {DDX:g}: terminal velocity against Schiller-Naumann "
                       f"({sc.reference()[0] * 1e3:.1f} mm/s)",
             "bed": "Fluidised bed `--short`, d = 2 mm (d/dx = 0.57): u_mf against the Ergun / bed-weight "
                    "intersection"}
    out = ["# Run time against error (Pareto)", "",
           f"Made by `{command}` on {when} (2 cores shared with other work, solver under `nice -n 5`: run times "
           "are indicative to some 10 %). Run time = wall time of the solver process. A point is on the Pareto "
           "front when no other point of the same case is at least as fast and at least as accurate (|error|). "
           "Plot: `docs/pareto.png`. The sphere case is the one of `tools/sphere_comparison.py` "
           "(d = 2 mm, rho_p 1500 kg/m3, nu 2e-6 m2/s, box 20 d wide, deltaT 1e-3 s); `diffusion` runs use "
           "`form conservative; smoothExchange yes; sizeRatioThreshold 0.2; alphaMin 0.3` unless the label "
           "says otherwise; steps = `diffusionSteps`.", ""]
    for case in ("sphere", "bed"):
        sel = [r for r in rows if r["case"] == case]
        if not sel:
            continue
        out += [f"## {title[case]}", "", "| settings | error | run time s | Pareto front | note |",
                "|---|---|---|---|---|"]
        for r in sorted(sel, key=lambda r: r.get("wall_s") or 0):
            if r.get("status") != "completed":
                out.append(f"| {r['label']} | {r.get('status')} | - | - | |")
                continue
            note = f"the same terminal velocity (to all digits) as `{r['same_as']}`" if r.get("same_as") else ""
            if r["label"] in MARKED:
                note = (MARKED[r["label"]] + "; " + note).strip("; ")
            out.append(f"| {r['label']} | {100 * r['error']:+.1f} % | {r['wall_s']:.1f} | "
                       f"{'**yes**' if r['front'] else 'no'} | {note} |")
        front = [r["label"] for r in sorted(sel, key=lambda r: r.get("wall_s") or 0) if r.get("front")]
        out += ["", "On the front: " + "; ".join(front) + ".", ""]
    return "\n".join(out)


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cases = [c for c in ("sphere", "bed") if any(r["case"] == c and r.get("status") == "completed" for r in rows)]
    fig, axes = plt.subplots(1, len(cases), figsize=(6.4 * len(cases), 5.0), squeeze=False)
    markers = {"centre": "s", "divided": "D", "diffusion cellValue": "o", "diffusion sizeWeighted": "^",
               "diffusion other": "v", "diffusion": "o"}
    for ax, case in zip(axes[0], cases):
        pts = [r for r in rows if r["case"] == case and r.get("status") == "completed"]
        for fam in dict.fromkeys(r["family"] for r in pts):
            sel = [r for r in pts if r["family"] == fam]
            ax.scatter([r["wall_s"] for r in sel], [100 * abs(r["error"]) for r in sel], marker=markers.get(fam, "o"),
                       s=42, label=fam, zorder=3)
        for label, marker in ((RECOMMENDED_LABEL, "*"), (DEFAULTS_LABEL, "X")):
            hit = [r for r in pts if r["label"] == label]
            if hit:
                ax.scatter([hit[0]["wall_s"]], [100 * abs(hit[0]["error"])], marker=marker, s=160, facecolors="none",
                           edgecolors="k", zorder=4, label=MARKED[label].split(" (")[0])
        front = sorted((r for r in pts if r["front"]), key=lambda r: r["wall_s"])
        ax.step([r["wall_s"] for r in front], [100 * abs(r["error"]) for r in front], where="post", color="k",
                lw=1.0, ls="--", label="Pareto front", zorder=2)
        shown = set()
        for r in front:
            if r["error"] in shown:   # a repeat of the same result: one label
                continue
            shown.add(r["error"])
            text = r["label"].replace("diffusion b", "b") if case == "sphere" else r["label"]
            ax.annotate(text, (r["wall_s"], 100 * abs(r["error"])), fontsize=6.5, xytext=(4, 4),
                        textcoords="offset points")
        ax.set_xlabel("solver wall time (s)")
        ax.set_ylabel("|terminal velocity error| vs Schiller-Naumann (%)" if case == "sphere"
                      else "|u_mf error| vs Ergun / bed weight (%)")
        ax.set_title(f"Settling sphere, d/dx = {DDX:g}" if case == "sphere"
                     else "Fluidised bed --short, d = 2 mm (d/dx = 0.57)")
        if case == "sphere":
            ax.set_yscale("log")
        else:
            ax.set_ylim(0, 1.15 * max(100 * abs(r["error"]) for r in pts))
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle("Run time against error of the voidage models and settings")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--no-bed", action="store_true", help="skip the fluidised bed")
    ap.add_argument("--keep", help="keep the run folders here")
    ap.add_argument("--json", help="write the rows as JSON")
    ap.add_argument("--replot", help="redraw from this --json file (no runs)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "pareto.md"))
    ap.add_argument("--png", default=str(ROOT / "docs" / "pareto.png"))
    a = ap.parse_args(argv)
    if a.replot:
        saved = json.loads(Path(a.replot).read_text())
        rows = [with_bed_error(r) if r["case"] == "bed" else r for r in saved["rows"]]
        command, when = saved["command"], saved["date"]
    else:
        command = "tools/pareto.py " + " ".join(argv if argv is not None else sys.argv[1:])
        when = time.strftime("%Y-%m-%d")
        work = Path(a.keep or tempfile.mkdtemp(prefix="pareto_")).resolve()
        try:
            rows = run_spheres(work) + ([] if a.no_bed else run_beds(work))
        finally:
            if not a.keep:
                shutil.rmtree(work, ignore_errors=True)
    mark_front(rows)
    if a.json:
        Path(a.json).write_text(json.dumps({"command": command.strip(), "date": when, "rows": rows}, indent=1))
    # a hand-written "## Conclusions" section at the end of the old file is kept
    old = Path(a.out).read_text() if Path(a.out).is_file() else ""
    kept = old[old.index("\n## Conclusions"):] if "\n## Conclusions" in old else ""
    Path(a.out).write_text(markdown(rows, command.strip(), when).rstrip("\n") + "\n" + kept)
    plot(rows, a.png)
    print(Path(a.out).read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
