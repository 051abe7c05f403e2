#!/usr/bin/python3
"""Render a picture of an `sphcut run` result (for the README and the docs).

Reads one frame of a run's output -- by default the last frame listed in
DIR/particles.pvd -- and draws the material particles (point array "kind" 0, and hybrids, kind 2) at
their current positions, coloured by |displacement|, over the outline of the
undeformed body (reference positions = points - displacement, bounding box padded by
half a lattice spacing, i.e. the body's surface; see docs/scene-format.md).

This is a documentation tool, not part of the build or of CI. It needs Debian's
matplotlib and numpy (`apt-get install -y python3-matplotlib`); run it with the
system interpreter:

    build/sphcut run --out /tmp/readme_run
    /usr/bin/python3 scripts/render_result.py /tmp/readme_run \\
        -o docs/images/thesis_vertical_cut.png

INPUT may be a run directory, its particles.pvd, or a single particles_NNNNNN.vtu.
"""

import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")  # headless: no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from vtk_figure import (draw_box, pvd_frames, read_vtu, reference_box,  # noqa: E402
                        save, set_equal_view, time_title)

TOOL = "render_result"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("input", help="run directory, particles.pvd or a .vtu frame")
    parser.add_argument("-o", "--output", default="result.png", help="PNG to write")
    parser.add_argument("--title", help="title (default: scene name and time)")
    parser.add_argument("--elev", type=float, default=10, help="view elevation (degrees)")
    parser.add_argument("--azim", type=float, default=-75, help="view azimuth (degrees)")
    parser.add_argument("--dpi", type=int, default=100,
                        help="resolution (the figure is 9 x 7 in: 900 x 700 px at 100)")
    args = parser.parse_args()

    time = None
    if os.path.isdir(args.input):
        vtu, time = pvd_frames(os.path.join(args.input, "particles.pvd"), TOOL)[-1]
    elif args.input.endswith(".pvd"):
        vtu, time = pvd_frames(args.input, TOOL)[-1]
    else:
        vtu = args.input
    run_dir = os.path.dirname(os.path.abspath(vtu))

    points, arrays, time_value = read_vtu(vtu, TOOL)
    if time_value is not None:
        time = time_value
    for name in ("displacement", "kind"):
        if name not in arrays:
            sys.exit(f"render_result: {vtu} has no point array '{name}'")
    material = arrays["kind"][:, 0] != 1  # material and hybrid
    if not np.any(material):
        sys.exit(f"render_result: {vtu} has no material particles (kind 0 or 2)")
    x = points[material]
    d = arrays["displacement"][material]
    magnitude = np.linalg.norm(d, axis=1)
    lo, hi = reference_box(x - d)

    fig = plt.figure(figsize=(9, 7), dpi=args.dpi)
    ax = fig.add_subplot(projection="3d")
    draw_box(ax, lo, hi, linewidth=0.8)
    scatter = ax.scatter(x[:, 0], x[:, 1], x[:, 2], c=magnitude, cmap="viridis", s=26,
                         depthshade=False, edgecolors="k", linewidths=0.25)
    bar = fig.colorbar(scatter, ax=ax, shrink=0.7, pad=0.08)
    bar.set_label("|displacement|")
    # Over the union of both shapes.
    set_equal_view(ax, np.minimum(lo, x.min(axis=0)), np.maximum(hi, x.max(axis=0)),
                   args.elev, args.azim)

    title = args.title
    if title is None:
        title = time_title(run_dir, "sphcut result", time)
        title += f" ({np.count_nonzero(material)} material particles; lines: reference body)"
    ax.set_title(title)
    save(fig, args.output, args.dpi)
    print(f"render_result: wrote {args.output} from {vtu}")


if __name__ == "__main__":
    main()
