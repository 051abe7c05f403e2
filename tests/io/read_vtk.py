#!/usr/bin/python3
"""Checks sphcut's VTK output with VTK's own readers, so that "ParaView can open it"
is tested rather than assumed.

Usage: read_vtk.py FILE.vtu FILE.pvd EXPECTED.json

EXPECTED.json (written by tests/io/vtk_test.cpp):
  {"points": N, "material": M, "ghost": G, "time": t,
   "particles": [{"id": i, "kind": k, "point": [x,y,z], "displacement": [...],
                  "velocity": [...]}, ...],       # any subset of the particles
   "frames": [{"time": t, "file": "relative.vtu", "points": N}, ...]}

Exits 0 when everything matches, 1 on a mismatch, 2 on bad usage, 3 if vtk is missing.
"""
import json
import math
import os
import sys
import xml.etree.ElementTree as ET

try:
    from vtkmodules.vtkCommonCore import vtkStringOutputWindow, vtkOutputWindow
    from vtkmodules.vtkCommonDataModel import vtkUnstructuredGrid
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader
except ImportError as error:  # pragma: no cover - environment problem, not a test result
    print(f"read_vtk.py: cannot import vtk ({error}); install python3-vtk9 "
          "(scripts/setup.sh does)", file=sys.stderr)
    sys.exit(3)

VTK_VERTEX = 1
VTK_UNSIGNED_CHAR = 3
VTK_INT = 6
VTK_DOUBLE = 11

failures = []


def check(condition, message):
    if not condition:
        failures.append(message)
    return condition


# VTK reports parse problems through its output window instead of raising; capture them
# so that a file VTK only half understands fails the test.
log = vtkStringOutputWindow()
vtkOutputWindow.SetInstance(log)


def load(path):
    reader = vtkXMLUnstructuredGridReader()
    if not check(reader.CanReadFile(path), f"{path}: VTK cannot read it as a .vtu"):
        return None
    seen = len(log.GetOutput())  # only this file's messages count
    reader.SetFileName(path)
    reader.Update()
    messages = log.GetOutput()[seen:]
    check(not messages.strip(), f"{path}: VTK reported: {messages.strip()}")
    grid = reader.GetOutput()
    check(isinstance(grid, vtkUnstructuredGrid), f"{path}: not an unstructured grid")
    return grid


def check_array(grid, name, vtk_type, components, count):
    array = grid.GetPointData().GetArray(name)
    if not check(array is not None, f"point data '{name}' missing"):
        return None
    check(array.GetDataType() == vtk_type,
          f"'{name}': VTK type {array.GetDataType()}, expected {vtk_type}")
    check(array.GetNumberOfComponents() == components,
          f"'{name}': {array.GetNumberOfComponents()} components, expected {components}")
    check(array.GetNumberOfTuples() == count,
          f"'{name}': {array.GetNumberOfTuples()} tuples, expected {count}")
    return array


def close(a, b, exact):
    # Points, displacements and material velocities must round-trip bit for bit; ghost
    # velocities are computed along a different path in the test, so allow rounding.
    if exact:
        return a == b
    return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-15)


def check_vtu(path, expected):
    grid = load(path)
    if grid is None:
        return
    n = expected["points"]
    check(grid.GetNumberOfPoints() == n, f"{grid.GetNumberOfPoints()} points, expected {n}")
    check(grid.GetNumberOfCells() == n, f"{grid.GetNumberOfCells()} cells, expected {n}")
    for c in range(grid.GetNumberOfCells()):
        if not check(grid.GetCellType(c) == VTK_VERTEX and grid.GetCell(c).GetNumberOfPoints() == 1
                     and grid.GetCell(c).GetPointId(0) == c, f"cell {c} is not vertex {c}"):
            break

    displacement = check_array(grid, "displacement", VTK_DOUBLE, 3, n)
    velocity = check_array(grid, "velocity", VTK_DOUBLE, 3, n)
    kind = check_array(grid, "kind", VTK_UNSIGNED_CHAR, 1, n)
    ids = check_array(grid, "id", VTK_INT, 1, n)
    if None in (displacement, velocity, kind, ids):
        return

    kinds = [int(kind.GetValue(i)) for i in range(n)]
    check(kinds.count(0) == expected["material"],
          f"{kinds.count(0)} material particles, expected {expected['material']}")
    check(kinds.count(1) == expected["ghost"],
          f"{kinds.count(1)} ghosts, expected {expected['ghost']}")
    check(all(ids.GetValue(i) == i for i in range(n)), "'id' is not the particle index")

    time = grid.GetFieldData().GetArray("TimeValue")
    if check(time is not None, "field data 'TimeValue' missing"):
        check(time.GetValue(0) == expected["time"],
              f"TimeValue {time.GetValue(0)!r}, expected {expected['time']!r}")

    points = grid.GetPoints()
    for particle in expected["particles"]:
        i = particle["id"]
        check(kinds[i] == particle["kind"], f"particle {i}: kind {kinds[i]}")
        material = particle["kind"] == 0
        for label, got, exact in (("point", points.GetPoint(i), True),
                                  ("displacement", displacement.GetTuple3(i), True),
                                  ("velocity", velocity.GetTuple3(i), material)):
            want = particle[label]
            check(all(close(g, w, exact) for g, w in zip(got, want)),
                  f"particle {i}: {label} {list(got)!r}, expected {want!r}")
        # The geometry must be the deformed configuration: xi + d.
        ref = particle["reference"]
        check(all(p == r + d for p, r, d in zip(points.GetPoint(i), ref,
                                                 displacement.GetTuple3(i))),
              f"particle {i}: point is not reference + displacement")


def check_pvd(path, expected):
    root = ET.parse(path).getroot()
    check(root.tag == "VTKFile" and root.get("type") == "Collection",
          f"{path}: root is <{root.tag} type={root.get('type')!r}>, expected a Collection")
    collection = root.find("Collection")
    if not check(collection is not None, f"{path}: no <Collection>"):
        return
    datasets = collection.findall("DataSet")
    frames = expected["frames"]
    check(len(datasets) == len(frames), f"{len(datasets)} datasets, expected {len(frames)}")
    base = os.path.dirname(os.path.abspath(path))
    for dataset, frame in zip(datasets, frames):
        check(float(dataset.get("timestep")) == frame["time"],
              f"timestep {dataset.get('timestep')!r}, expected {frame['time']!r}")
        check(dataset.get("file") == frame["file"],
              f"file {dataset.get('file')!r}, expected {frame['file']!r}")
        check(dataset.get("part") == "0" and dataset.get("group") == "",
              f"{frame['file']}: part/group attributes wrong")
        file = os.path.join(base, dataset.get("file"))
        if check(os.path.isfile(file), f"{file} referenced by the .pvd does not exist"):
            grid = load(file)
            if grid is not None:
                check(grid.GetNumberOfPoints() == frame["points"],
                      f"{file}: {grid.GetNumberOfPoints()} points, expected {frame['points']}")


def main(argv):
    if len(argv) != 4:
        print(__doc__, file=sys.stderr)
        return 2
    vtu, pvd, expected_file = argv[1:]
    with open(expected_file) as f:
        expected = json.load(f)
    check_vtu(vtu, expected)
    check_pvd(pvd, expected)
    for message in failures[:50]:
        print("read_vtk.py:", message, file=sys.stderr)
    if len(failures) > 50:
        print(f"read_vtk.py: ... and {len(failures) - 50} more", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
