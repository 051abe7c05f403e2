"""What scripts/render_result.py and scripts/render_surface.py share: reading sphcut's
ASCII VTK output, the undeformed body's outline and the equal-aspect 3D view.

A documentation helper, not part of the build; both scripts import it from their own
folder (`/usr/bin/python3 scripts/render_*.py` puts scripts/ on sys.path).
"""

import json
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np


def fail(tool, message):
    sys.exit(f"{tool}: {message}")


def pvd_frames(pvd_path, tool):
    """[(path, time)] of the datasets listed in a .pvd, in time order."""
    root = ET.parse(pvd_path).getroot()
    datasets = root.findall("./Collection/DataSet")
    if not datasets:
        fail(tool, f"{pvd_path} lists no frames")
    frames = [(os.path.join(os.path.dirname(pvd_path), d.get("file")),
               float(d.get("timestep", "nan"))) for d in datasets]
    return sorted(frames, key=lambda f: f[1])


def read_array(element, tool, dtype=float):
    """An ASCII VTK DataArray as a numpy array shaped (tuples, components)."""
    if element is None:
        fail(tool, "missing DataArray")
    if element.get("format", "ascii") != "ascii":
        fail(tool, "only ASCII VTK files are supported")
    values = np.array((element.text or "").split(), dtype=dtype)
    components = int(element.get("NumberOfComponents", "1"))
    return values.reshape(-1, components)


def time_value(root, kind, tool):
    """The TimeValue field of a VTK file's root (kind: UnstructuredGrid or PolyData)."""
    for a in root.findall(f"./{kind}/FieldData/DataArray"):
        if a.get("Name") == "TimeValue":
            return float(read_array(a, tool)[0, 0])
    return None


def read_vtu(path, tool):
    """Points, point-data arrays and the TimeValue field (or None) of an ASCII .vtu."""
    root = ET.parse(path).getroot()
    piece = root.find("./UnstructuredGrid/Piece")
    if piece is None:
        fail(tool, f"{path} is not a VTK UnstructuredGrid file")
    points = read_array(piece.find("./Points/DataArray"), tool)
    arrays = {a.get("Name"): read_array(a, tool)
              for a in piece.findall("./PointData/DataArray")}
    return points, arrays, time_value(root, "UnstructuredGrid", tool)


def lattice_spacing(reference):
    """Smallest non-zero gap between distinct reference coordinates along any axis."""
    gaps = []
    for axis in range(3):
        values = np.unique(np.round(reference[:, axis], 9))
        if len(values) > 1:
            gaps.append(np.min(np.diff(values)))
    return min(gaps) if gaps else 0.0


def reference_box(reference):
    """(lo, hi) of the undeformed body: the particles' box padded by half a spacing."""
    half = 0.5 * lattice_spacing(reference)
    return reference.min(axis=0) - half, reference.max(axis=0) + half


def draw_box(ax, lo, hi, linewidth):
    """The 12 edges of an axis-aligned box, as thin grey lines."""
    corners = [np.array([x, y, z]) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
               for z in (lo[2], hi[2])]
    for i, a in enumerate(corners):
        for b in corners[i + 1:]:
            if np.count_nonzero(a != b) == 1:
                ax.plot(*zip(a, b), color="0.35", linewidth=linewidth, linestyle="-")


def set_equal_view(ax, lo, hi, elev, azim):
    """The same scale on all three axes over the box lo..hi, labelled, seen from (elev, azim)."""
    centre = 0.5 * (lo + hi)
    radius = 0.5 * np.max(hi - lo)
    ax.set_xlim(centre[0] - radius, centre[0] + radius)
    ax.set_ylim(centre[1] - radius, centre[1] + radius)
    ax.set_zlim(centre[2] - radius, centre[2] + radius)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.view_init(elev=elev, azim=azim)


def scene_name(run_dir, fallback):
    """The scene named in the run's summary.json, else the directory's name."""
    summary = os.path.join(run_dir, "summary.json")
    try:
        with open(summary, encoding="utf-8") as f:
            return json.load(f)["scene"]
    except (OSError, ValueError, KeyError):
        return os.path.basename(os.path.normpath(run_dir)) or fallback


def time_title(run_dir, fallback, time):
    """'scene, t = ...' for a figure's default title."""
    title = scene_name(run_dir, fallback)
    if time is not None:
        title += f", t = {time:.4g}"
    return title


def save(fig, output, dpi):
    """Write the figure, creating the output's folder."""
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(output)), exist_ok=True)
    fig.savefig(output, dpi=dpi)
