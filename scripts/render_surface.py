#!/usr/bin/python3
"""Render the organ surface an `sphcut run` writes (for the README and the docs).

Reads one surface frame of a run's output -- by default the last frame listed in
DIR/surface.pvd -- and draws its triangles (VTK XML PolyData, ASCII: Points,
PointData Normals, Polys connectivity/offsets), flat-shaded by the angle between
each triangle's normal and a fixed light direction. If the matching
particles_NNNNNN.vtu is there, the undeformed body's outline is drawn as thin
lines (reference positions = points - displacement of the material particles,
kind 0, bounding box padded by half a lattice spacing, i.e. the body's surface;
as in scripts/render_result.py). The number of separate pieces (connected
components of the mesh) is printed and put in the title, so a cut that has gone
through the body shows as "2 pieces".

This is a documentation tool, not part of the build or of CI. It needs Debian's
matplotlib and numpy (`apt-get install -y python3-matplotlib python3-numpy`); run
it with the system interpreter:

    build/sphcut run --out /tmp/surface_run --steps 200
    /usr/bin/python3 scripts/render_surface.py /tmp/surface_run \\
        -o docs/images/thesis_vertical_cut_surface.png

INPUT may be a run directory, its surface.pvd, or a single surface_NNNNNN.vtp;
--frame STEP picks the frame written at that step instead of the last one.
"""

import argparse
import os
import re
import xml.etree.ElementTree as ET

import matplotlib

matplotlib.use("Agg")  # headless: no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

import vtk_figure  # noqa: E402
from vtk_figure import (draw_box, pvd_frames, read_array, read_vtu,  # noqa: E402
                        reference_box, save, set_equal_view, time_title, time_value)

# Light mostly from above, a little from the front (-y) and the right (+x): tops
# brightest, front faces lit, side faces (the cut faces among them) darker; flesh-like grey.
LIGHT = np.array([0.1, -0.5, 0.85])
BASE_COLOUR = np.array([0.86, 0.72, 0.66])
TOOL = "render_surface"


def fail(message):
    vtk_figure.fail(TOOL, message)


def step_of(path):
    """The step number NNNNNN in a file name like surface_NNNNNN.vtp, or None."""
    match = re.search(r"_(\d+)\.vt[pu]$", os.path.basename(path))
    return int(match.group(1)) if match else None


def pick_frame(pvd_path, step):
    """(path, time) of the frame at `step` (None: the last frame) of a .pvd."""
    frames = pvd_frames(pvd_path, TOOL)
    if step is None:
        return frames[-1]
    for path, time in frames:
        if step_of(path) == step:
            return path, time
    steps = ", ".join(str(step_of(p)) for p, _ in frames)
    fail(f"{pvd_path} has no frame at step {step} (steps: {steps})")


def read_vtp(path):
    """(points, triangles as index triples, point normals or None, time or None)."""
    root = ET.parse(path).getroot()
    piece = root.find("./PolyData/Piece")
    if piece is None:
        fail(f"{path} is not a VTK PolyData file")
    points = read_array(piece.find("./Points/DataArray"), TOOL)
    polys = {a.get("Name"): a for a in piece.findall("./Polys/DataArray")}
    if "connectivity" not in polys or "offsets" not in polys:
        fail(f"{path} has no Polys connectivity/offsets")
    connectivity = read_array(polys["connectivity"], TOOL, dtype=np.int64)[:, 0]
    offsets = read_array(polys["offsets"], TOOL, dtype=np.int64)[:, 0]
    sizes = np.diff(np.concatenate(([0], offsets)))
    if np.any(sizes != 3):
        fail(f"{path}: only triangle meshes are supported")
    triangles = connectivity.reshape(-1, 3)
    normals = None
    for a in piece.findall("./PointData/DataArray"):
        if a.get("Name") == "Normals":
            normals = read_array(a, TOOL)
    return points, triangles, normals, time_value(root, "PolyData", TOOL)


def outline_of(vtu):
    """(lo, hi) of the undeformed body from a particles .vtu, or None."""
    if not os.path.isfile(vtu):
        return None
    points, arrays, _ = read_vtu(vtu, TOOL)
    if "displacement" not in arrays or "kind" not in arrays:
        return None
    material = arrays["kind"][:, 0] == 0
    if not np.any(material):
        return None
    return reference_box(points[material] - arrays["displacement"][material])


def count_pieces(n_points, triangles):
    """Number of connected components of the triangle mesh (union-find on vertices)."""
    parent = np.arange(n_points)

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b, c in triangles:
        ra, rb, rc = find(a), find(b), find(c)
        parent[rb] = ra
        parent[find(rc)] = ra
    used = np.unique(triangles)
    return len({find(i) for i in used})


def face_normals(points, triangles, point_normals):
    """Unit triangle normals, oriented like the mean vertex normal when given."""
    p = points[triangles]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    if point_normals is not None and len(point_normals) == len(points):
        mean = point_normals[triangles].sum(axis=1)
        flip = np.einsum("ij,ij->i", n, mean) < 0
        n[flip] *= -1
    length = np.linalg.norm(n, axis=1)
    length[length == 0] = 1
    return n / length[:, None]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("input", help="run directory, surface.pvd or a surface .vtp frame")
    parser.add_argument("-o", "--output", default="surface.png", help="PNG to write")
    parser.add_argument("--frame", type=int, metavar="STEP",
                        help="frame written at this step (default: the last)")
    parser.add_argument("--title", help="title (default: scene name, time, pieces)")
    parser.add_argument("--elev", type=float, default=32, help="view elevation (degrees)")
    parser.add_argument("--azim", type=float, default=-62, help="view azimuth (degrees)")
    parser.add_argument("--no-outline", action="store_true",
                        help="do not draw the undeformed body's outline")
    parser.add_argument("--dpi", type=int, default=100,
                        help="resolution (the figure is 9 x 7 in: 900 x 700 px at 100)")
    args = parser.parse_args()

    time = None
    if os.path.isdir(args.input):
        pvd = os.path.join(args.input, "surface.pvd")
        if not os.path.isfile(pvd):
            fail(f"{args.input} has no surface.pvd (does the scene write a surface?)")
        vtp, time = pick_frame(pvd, args.frame)
    elif args.input.endswith(".pvd"):
        vtp, time = pick_frame(args.input, args.frame)
    else:
        if args.frame is not None:
            fail("--frame needs a run directory or a .pvd, not a single .vtp")
        vtp = args.input
        pvd = os.path.join(os.path.dirname(os.path.abspath(vtp)), "surface.pvd")
        if os.path.isfile(pvd):  # the .vtp itself carries no time
            for path, t in pvd_frames(pvd, TOOL):
                if os.path.basename(path) == os.path.basename(vtp):
                    time = t
    run_dir = os.path.dirname(os.path.abspath(vtp))

    points, triangles, normals, time_value = read_vtp(vtp)
    if time_value is not None:
        time = time_value
    if len(triangles) == 0:
        fail(f"{vtp} has no triangles")
    pieces = count_pieces(len(points), triangles)

    n = face_normals(points, triangles, normals)
    light = LIGHT / np.linalg.norm(LIGHT)
    lambert = np.clip(n @ light, 0.0, 1.0)
    shade = 0.35 + 0.65 * lambert  # ambient + diffuse
    colours = np.clip(BASE_COLOUR[None, :] * shade[:, None], 0, 1)

    fig = plt.figure(figsize=(9, 7), dpi=args.dpi)
    ax = fig.add_subplot(projection="3d")
    mesh = Poly3DCollection(points[triangles], facecolors=colours, edgecolors="none",
                            linewidths=0)
    ax.add_collection3d(mesh)

    all_lo, all_hi = points.min(axis=0), points.max(axis=0)
    box = None
    if not args.no_outline:
        step = step_of(vtp)
        if step is not None:
            box = outline_of(os.path.join(run_dir, f"particles_{step:06d}.vtu"))
    if box is not None:
        lo, hi = box
        draw_box(ax, lo, hi, linewidth=0.7)
        all_lo, all_hi = np.minimum(all_lo, lo), np.maximum(all_hi, hi)
    # Over the union of both shapes.
    set_equal_view(ax, all_lo, all_hi, args.elev, args.azim)

    title = args.title
    if title is None:
        title = time_title(run_dir, "sphcut surface", time)
        title += f": surface, {pieces} piece{'s' if pieces != 1 else ''}"
        if box is not None:
            title += " (lines: reference body)"
    ax.set_title(title)
    save(fig, args.output, args.dpi)
    print(f"render_surface: wrote {args.output} from {vtp} "
          f"({len(triangles)} triangles, {pieces} piece{'s' if pieces != 1 else ''})")


if __name__ == "__main__":
    main()
