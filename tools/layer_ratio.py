#!/usr/bin/python3
"""The coupling-layer cost of `diffusion` against `centre` (issue 5), measured in paired runs: the
two serial runs of a case go side by side on the two cores, so that both see the same spell of a
host whose speed drifts by tens of percent between consecutive runs (which sequential profiles,
tools/profile_cases.py, cannot separate from the models). Each pair is run twice, with the start
order swapped.

    /usr/bin/python3 tools/layer_ratio.py [--only bed,binary,sphere2,bedfine] [--binary-end-time 0.3]
                                          [--keep DIR] [--update docs/performance.md]

Per run the mean coupling layer (locate + voidage + interpolation + force models + exchange +
diagnostics, ms per step after the first 10; tools/case_profile.py) and the fluid stage; per
pair the ratio of the layers, and the same ratio with each layer divided by its own run's fluid
stage (the fluid solve does the same work with either model, so it measures the run's speed).
The runs are the tutorials with the settings of tools/profile_cases.py (`diffusion`: the model
reference's recommended settings, + sizeWeighted). `sphere2` is the d/dx = 2 settling sphere of
tools/sphere_comparison.py (one particle, 40 368 cells, 280 steps; `centre` + cellValue against
its d/dx > 1 `diffusion` settings, smoothExchange on), the one coupled scene here at the d/dx of
issue 5's target. `bedfine` is the bed with no coarse particle: `diffusion` with
sizeRatioThreshold 1 (the bed's d/dx is 0.57, so the diffusion is skipped) against `centre`, both
with cellValue, for issue 5's "equal within 5 % when no particle is coarse".
"""
import os
import sys
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import case_profile  # noqa: E402
import profile_cases  # noqa: E402
import sphere_comparison  # noqa: E402

BEGIN, END = "<!-- layer-ratio:begin -->", "<!-- layer-ratio:end -->"
NAMES = {"bed": "fluidisedBed --short", "binary": "binarySegregation --ci",
         "sphere2": "settlingSphere, d/dx = 2",
         "bedfine": "fluidisedBed --short, no coarse particle (threshold 1, cellValue)"}
# The bed's `diffusion` entries with a size threshold above its d/dx = 0.57.
FINE_ONLY = profile_cases.DIFFUSION.replace("sizeRatioThreshold 0.2", "sizeRatioThreshold 1")


def run_sphere2(model, folder, base):
    """The d/dx = 2 settling sphere with `model`'s settings; returns its CFD folder."""
    r = sphere_comparison.run_case(folder, base, 2.0, model, *sphere_comparison.MODELS[model])
    if r["status"] != "completed":
        raise RuntimeError(f"{r['label']}: {r['status']}: {r.get('message', '')}")
    return os.path.join(r["case"], "CFD")


def pair(case, order, folder, binary_end):
    """Runs the two models of `case` at once (started in `order`); returns their stage means."""
    os.makedirs(folder, exist_ok=True)
    threads, failures, cfd = [], [], {}
    base = None
    if case == "sphere2":
        base = sphere_comparison.Base(folder)
        base.get()  # the tutorial base both runs copy, built before they start

    def run(model):
        try:
            if case == "sphere2":
                cfd[model] = run_sphere2(model, os.path.join(folder, model), base)
            elif case == "bedfine":
                profile_cases.run("bed", model, 1, os.path.join(folder, model), binary_end,
                                  diffusion=FINE_ONLY, interpolation="cellValue")
                cfd[model] = os.path.join(folder, model, "CFD")
            else:
                profile_cases.run(case, model, 1, os.path.join(folder, model), binary_end)
                cfd[model] = os.path.join(folder, model, "CFD")
        except BaseException as e:  # noqa: BLE001 (reported below, after both runs end)
            failures.append(f"{model}: {e!r}")

    for model in order:
        t = threading.Thread(target=run, args=(model,))
        t.start()
        threads.append(t)
        time.sleep(1)  # the start order is the only difference between the two pairs
    for t in threads:
        t.join()
    if failures:
        sys.exit(f"layer_ratio.py: {case} in {folder}: " + "; ".join(failures))
    return {m: case_profile.stage_means(case_profile.rows(cfd[m])[10:]) for m in order}


def main():
    args, scratch = profile_cases.case_arguments(__doc__.split("\n")[0],
                                                 "bed,binary,sphere2,bedfine", "layer ratio")
    rows, start = [], time.time()
    for case in args.only.split(","):
        for order in (("centre", "diffusion"), ("diffusion", "centre")):
            folder = os.path.join(scratch, f"{case}-{order[0]}-first")
            means = pair(case, order, folder, args.binary_end_time)
            c, d = means["centre"], means["diffusion"]
            raw = d["layer"] / c["layer"]
            normalised = (d["layer"] / d["wallFluid"]) / (c["layer"] / c["wallFluid"])
            name = NAMES[case] + (f", {args.binary_end_time:g} s" if case == "binary" else "")
            rows.append(f"| {name} | {order[0]} | {c['layer']:.3f} | {c['wallFluid']:.2f} | "
                        f"{d['layer']:.3f} | {d['wallFluid']:.2f} | {raw:.2f} | {normalised:.2f} |")
            print(rows[-1], flush=True)
    command = "tools/layer_ratio.py " + " ".join(sys.argv[1:])
    block = (f"{BEGIN}\nMade by `{command.strip()}` on {time.strftime('%Y-%m-%d %H:%M')} "
             f"({time.time() - start:.0f} s; serial runs two at a time on the 2 cores; ms per "
             "coupling step, means over the steps after the first 10).\n\n"
             "| case | started first | `centre` layer | `centre` fluid | `diffusion` layer | "
             "`diffusion` fluid | layer ratio | ratio per fluid time |\n"
             "|---|---|---|---|---|---|---|---|\n" + "\n".join(rows) + f"\n{END}")
    print("\n" + block)
    if args.update:
        case_profile.replace_block(args.update, BEGIN, END, block)


if __name__ == "__main__":
    main()
