#!/usr/bin/python3
"""Write a ParaView time-series file for LIGGGHTS' particle dumps.

    tools/particles_series.py DEM/post/bed --dt 1e-5

finds DEM/post/bed_<step>.vtk (LIGGGHTS `dump custom/vtk`), and writes DEM/post/bed.vtk.series
(ParaView's JSON file-series format) with time = step x DEM dt, so the particles step in time
with the fluid (open CFD/case.foam and the .series file in one ParaView session).
"""
import argparse
import glob
import json
import os
import re


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("prefix", help="dump file prefix, e.g. DEM/post/bed for bed_<step>.vtk")
    parser.add_argument("--dt", type=float, required=True, help="DEM time step, s")
    args = parser.parse_args()
    pattern = re.compile(re.escape(os.path.basename(args.prefix)) + r"_(\d+)\.vtk$")
    files = []
    for path in glob.glob(args.prefix + "_*.vtk"):
        m = pattern.search(os.path.basename(path))
        if m:
            files.append((int(m.group(1)), os.path.basename(path)))
    if not files:
        raise SystemExit(f"particles_series.py: no {args.prefix}_<step>.vtk files")
    series = {"file-series-version": "1.0",
              "files": [{"name": name, "time": step * args.dt} for step, name in sorted(files)]}
    out = args.prefix + ".vtk.series"
    with open(out, "w") as f:
        json.dump(series, f, indent=1)
    print(f"{out}: {len(files)} files, t = {files[0][0] * args.dt:g} .. {max(files)[0] * args.dt:g} s")


if __name__ == "__main__":
    main()
