#!/usr/bin/python3
"""Wall-time split of a coupled run per coupling step, from the solver's coupling log.

    tools/case_profile.py CASE/CFD [LABEL] [--skip N]

Prints one Markdown table row: mean wall time per step (ms) of the DEM run, locate, voidage,
forces (interpolation + forces + exchange fields + diagnostics), fluid (PISO), the total, and the
share of the coupling layer (locate + voidage + forces) in the total; for logs that have them, the
parts of forces: interpolation (with the grad p and Du/Dt fields it needs), the force models,
the exchange fields (with smoothExchange) and the rest (diagnostics, particle files, the
implicit-drag split and the push to LIGGGHTS). The first N steps (default
10: octree build, first allocation) are skipped.
"""
import glob
import os
import sys



def replace_block(path, begin, end, block):
    """Writes `block` (which starts with `begin` and ends with `end`) over the old block between
    those markers in the file at `path`, or appends it if the file has none; a missing file is
    written with the block alone. The text outside the markers stays as it was."""
    if not os.path.isfile(path):
        open(path, "w").write(block + "\n")
        return
    text = open(path).read()
    if begin in text:
        text = text[:text.index(begin)] + block + text[text.index(end) + len(end):]
    else:
        text = text.rstrip("\n") + "\n\n" + block + "\n"
    open(path, "w").write(text)

def rows(cfd):
    out = []
    for path in sorted(glob.glob(os.path.join(cfd, "postProcessing", "cfdDemCoupling", "*", "coupling*.csv"))):
        with open(path) as f:
            header = f.readline().strip().split(",")
            out += [dict(zip(header, map(float, line.split(",")))) for line in f if line.strip()]
    return out


KEYS = ["wallDEM", "wallLocate", "wallVoidage", "wallForces", "wallFluid"]
PARTS = ["wallInterpolate", "wallExchange", "wallDiagnostics"]


def stage_means(data):
    """Mean wall time per step (ms) of each stage of `data` (coupling-log rows), with "total" and
    "layer" (locate + voidage + forces); for logs with the finer columns also their parts and
    "models" (forces less interpolation, exchange and diagnostics), else None for those."""
    mean = {k: 1e3 * sum(r[k] for r in data) / len(data) for k in KEYS}
    mean["total"] = sum(mean[k] for k in KEYS)
    mean["layer"] = mean["wallLocate"] + mean["wallVoidage"] + mean["wallForces"]
    if all(k in data[0] for k in PARTS):
        for k in PARTS:
            mean[k] = 1e3 * sum(r[k] for r in data) / len(data)
        mean["models"] = mean["wallForces"] - sum(mean[k] for k in PARTS)
    else:
        mean.update({k: None for k in PARTS + ["models"]})
    return mean


def main(argv):
    args = [a for a in argv if not a.startswith("--")]
    skip = int(argv[argv.index("--skip") + 1]) if "--skip" in argv else 10
    if "--skip" in argv:
        args.remove(str(skip))
    cfd = args[0]
    label = args[1] if len(args) > 1 else cfd
    data = rows(cfd)[skip:]
    if not data:
        sys.exit(f"case_profile.py: no coupling log rows in {cfd}")
    mean = stage_means(data)
    particles = int(data[-1]["nParticles"])
    header = ("| case | particles | steps | DEM ms | locate ms | voidage ms | forces ms | fluid ms "
              "| total ms | coupling layer |")
    row = (f"| {label} | {particles} | {len(data)} | " + " | ".join(f"{mean[k]:.3f}" for k in KEYS)
           + f" | {mean['total']:.3f} | {100 * mean['layer'] / mean['total']:.1f} % |")
    if mean["models"] is not None:
        # Logs since the finer split: forces = interpolation + force models + exchange + rest.
        header += " interp. ms | force models ms | exchange ms | diagnostics + push ms |"
        row += " " + " | ".join(f"{mean[k]:.3f}" for k in
                                ("wallInterpolate", "models", "wallExchange", "wallDiagnostics")) + " |"
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    print(row)

if __name__ == "__main__":
    main(sys.argv[1:])
