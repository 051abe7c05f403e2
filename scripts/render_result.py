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
import json
import os
import sys
import xml.etree.ElementTree as ET

import matplotlib

matplotlib.use("Agg")  # headless: no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def last_frame(pvd_path):
    """(path of the last .vtu listed in a .pvd, its time value)."""
    root = ET.parse(pvd_path).getroot()
    datasets = root.findall("./Collection/DataSet")
    if not datasets:
        sys.exit(f"render_result: {pvd_path} lists no frames")
    last = max(datasets, key=lambda d: float(d.get("timestep", "0")))
    path = os.path.join(os.path.dirname(pvd_path), last.get("file"))
    return path, float(last.get("timestep", "nan"))


def read_array(element):
    """An ASCII VTK DataArray as a numpy array shaped (tuples, components)."""
    if element.get("format", "ascii") != "ascii":
        sys.exit("render_result: only ASCII .vtu files are supported")
    values = np.array(element.text.split(), dtype=float)
    components = int(element.get("NumberOfComponents", "1"))
    return values.reshape(-1, components)


def read_vtu(path):
    """Points, point-data arrays and the TimeValue field (or None) of an ASCII .vtu."""
    root = ET.parse(path).getroot()
    piece = root.find("./UnstructuredGrid/Piece")
    if piece is None:
        sys.exit(f"render_result: {path} is not a VTK UnstructuredGrid file")
    points = read_array(piece.find("./Points/DataArray"))
    arrays = {a.get("Name"): read_array(a) for a in piece.findall("./PointData/DataArray")}
    time = None
    for a in root.findall("./UnstructuredGrid/FieldData/DataArray"):
        if a.get("Name") == "TimeValue":
            time = float(read_array(a)[0, 0])
    return points, arrays, time


def lattice_spacing(reference):
    """Smallest non-zero gap between distinct reference coordinates along any axis."""
    gaps = []
    for axis in range(3):
        values = np.unique(np.round(reference[:, axis], 9))
        if len(values) > 1:
            gaps.append(np.min(np.diff(values)))
    return min(gaps) if gaps else 0.0


def box_edges(lo, hi):
    """The 12 edges of an axis-aligned box as pairs of corners."""
    corners = [np.array([x, y, z]) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
               for z in (lo[2], hi[2])]
    edges = []
    for i, a in enumerate(corners):
        for b in corners[i + 1:]:
            if np.count_nonzero(a != b) == 1:
                edges.append((a, b))
    return edges


def scene_name(run_dir):
    summary = os.path.join(run_dir, "summary.json")
    try:
        with open(summary, encoding="utf-8") as f:
            return json.load(f)["scene"]
    except (OSError, ValueError, KeyError):
        return os.path.basename(os.path.normpath(run_dir)) or "sphcut result"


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
        vtu, time = last_frame(os.path.join(args.input, "particles.pvd"))
    elif args.input.endswith(".pvd"):
        vtu, time = last_frame(args.input)
    else:
        vtu = args.input
    run_dir = os.path.dirname(os.path.abspath(vtu))

    points, arrays, time_value = read_vtu(vtu)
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
    reference = x - d
    half = 0.5 * lattice_spacing(reference)
    lo = reference.min(axis=0) - half
    hi = reference.max(axis=0) + half

    fig = plt.figure(figsize=(9, 7), dpi=args.dpi)
    ax = fig.add_subplot(projection="3d")
    for a, b in box_edges(lo, hi):
        ax.plot(*zip(a, b), color="0.35", linewidth=0.8, linestyle="-")
    scatter = ax.scatter(x[:, 0], x[:, 1], x[:, 2], c=magnitude, cmap="viridis", s=26,
                         depthshade=False, edgecolors="k", linewidths=0.25)
    bar = fig.colorbar(scatter, ax=ax, shrink=0.7, pad=0.08)
    bar.set_label("|displacement|")

    # Equal aspect: the same scale on all three axes, over the union of both shapes.
    all_lo = np.minimum(lo, x.min(axis=0))
    all_hi = np.maximum(hi, x.max(axis=0))
    centre = 0.5 * (all_lo + all_hi)
    radius = 0.5 * np.max(all_hi - all_lo)
    ax.set_xlim(centre[0] - radius, centre[0] + radius)
    ax.set_ylim(centre[1] - radius, centre[1] + radius)
    ax.set_zlim(centre[2] - radius, centre[2] + radius)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.view_init(elev=args.elev, azim=args.azim)

    title = args.title
    if title is None:
        title = scene_name(run_dir)
        if time is not None:
            title += f", t = {time:.4g}"
        title += f" ({np.count_nonzero(material)} material particles; lines: reference body)"
    ax.set_title(title)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(args.output)), exist_ok=True)
    fig.savefig(args.output, dpi=args.dpi)
    print(f"render_result: wrote {args.output} from {vtu}")


if __name__ == "__main__":
    main()
