#!/usr/bin/python3
"""Writes the stress suite's generated inputs into DIR: meshes (VTK XML .vtu, .pvtu, legacy .vtk,
Exodus-named files) of every hostile class, and broken scene files. Usage: make_inputs.py DIR [N]
(N: cubes per box edge, default 4). Deterministic: the same DIR contents for the same N."""
import json
import os
import sys

import vtk

out, n = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 4
os.makedirs(out, exist_ok=True)
SIX_TETS = ((0, 1, 2, 6), (0, 2, 3, 6), (0, 3, 7, 6), (0, 7, 4, 6), (0, 4, 5, 6), (0, 5, 1, 6))


def box(n, scale=1.0, shift=(0.0, 0.0, 0.0), field=lambda x, y, z: 0.5 + 0.5 * x, hexes=False, twist=0.0):
    """A box [-0.5, 0.5]^3 * scale + shift of n^3 cubes (6 tets each, or hexes), point field "f"."""
    pts, f = vtk.vtkPoints(), vtk.vtkDoubleArray()
    pts.SetDataTypeToDouble()
    f.SetName("f")
    idx = lambda i, j, k: (k * (n + 1) + j) * (n + 1) + i
    import math
    for k in range(n + 1):
        for j in range(n + 1):
            for i in range(n + 1):
                x, y, z = i / n - 0.5, j / n - 0.5, k / n - 0.5
                a = twist * (z + 0.5)  # rotate each z layer: twisted (non-planar-faced) hexes
                xr, yr = x * math.cos(a) - y * math.sin(a), x * math.sin(a) + y * math.cos(a)
                pts.InsertNextPoint(xr * scale + shift[0], yr * scale + shift[1], z * scale + shift[2])
                f.InsertNextValue(field(x, y, z))
    g = vtk.vtkUnstructuredGrid()
    g.SetPoints(pts)
    g.GetPointData().AddArray(f)
    for k in range(n):
        for j in range(n):
            for i in range(n):
                c = [idx(i, j, k), idx(i + 1, j, k), idx(i + 1, j + 1, k), idx(i, j + 1, k),
                     idx(i, j, k + 1), idx(i + 1, j, k + 1), idx(i + 1, j + 1, k + 1), idx(i, j + 1, k + 1)]
                if hexes:
                    add(g, vtk.VTK_HEXAHEDRON, c)
                else:
                    for t in SIX_TETS:
                        add(g, vtk.VTK_TETRA, [c[v] for v in t])
    return g


def add(g, kind, ids):
    l = vtk.vtkIdList()
    for i in ids:
        l.InsertNextId(i)
    g.InsertNextCell(kind, l)


def write(g, name, binary=True):
    w = vtk.vtkXMLUnstructuredGridWriter()
    w.SetFileName(os.path.join(out, name))
    w.SetInputData(g)
    if not binary:
        w.SetDataModeToAscii()
    w.Write()


def cells_of(g):
    for c in range(g.GetNumberOfCells()):
        cell = g.GetCell(c)
        yield g.GetCellType(c), [cell.GetPointId(i) for i in range(cell.GetNumberOfPoints())]


def rebuilt(g, cells):
    h = vtk.vtkUnstructuredGrid()
    h.SetPoints(g.GetPoints())
    h.GetPointData().AddArray(g.GetPointData().GetArray("f"))
    for kind, ids in cells:
        add(h, kind, ids)
    return h


base = box(n)
write(base, "box.vtu")
# degenerate: every cell plus a zero-volume copy (four coplanar points of the cube face)
degenerate = list(cells_of(base))
degenerate += [(vtk.VTK_TETRA, [ids[0], ids[1], ids[2], ids[1]]) for _, ids in list(cells_of(base))[::3]]
write(rebuilt(base, degenerate), "degenerate.vtu")
# inverted: every other tet with two vertices swapped (negative orientation, same volume)
inverted = [(k, [ids[1], ids[0]] + ids[2:] if c % 2 else ids) for c, (k, ids) in enumerate(cells_of(base))]
write(rebuilt(base, inverted), "inverted.vtu")
write(box(n, hexes=True, twist=1.2), "twisted-hex.vtu")
write(box(n, hexes=True), "hex.vtu")
# duplicate: every cell listed twice (the density doubles: a valid, overlapping mesh)
write(rebuilt(base, list(cells_of(base)) * 2), "duplicate.vtu")
# overlapping: every cube as its 6 tets and again as 5 other tets (distinct cells covering the same
# space): the density doubles, as with half the unit distance
five = ((1, 0, 2, 5), (3, 2, 0, 7), (4, 5, 7, 0), (6, 7, 5, 2), (0, 2, 5, 7))
hexes = list(cells_of(box(n, hexes=True)))
write(rebuilt(base, list(cells_of(base)) + [(vtk.VTK_TETRA, [ids[v] for v in t]) for _, ids in hexes for t in five]),
      "overlapping.vtu")
# huge: one tet 1e4 times the box holding the box's field at its corners, plus the box
huge = box(n)
p0 = huge.GetPoints().GetNumberOfPoints()
for v in ((-5e3, -5e3, -5e3), (5e3, -5e3, -5e3), (0, 5e3, -5e3), (0, 0, 5e3)):
    huge.GetPoints().InsertNextPoint(*v)
    huge.GetPointData().GetArray("f").InsertNextValue(0.5)
add(huge, vtk.VTK_TETRA, [p0, p0 + 1, p0 + 2, p0 + 3])
write(huge, "huge-cell.vtu")
# scales and fields far from 1
write(box(n, scale=1e13, shift=(3e13, 0, 0)), "scale-1e13.vtu")
write(box(n, scale=1e-14, shift=(1.0, 0, 0)), "scale-1e-14.vtu")
write(box(n, field=lambda x, y, z: 1e-38 * (0.5 + 0.5 * x)), "field-1e-38.vtu")
write(box(n, field=lambda x, y, z: 1e30 * (0.5 + 0.5 * x)), "field-1e30.vtu")
write(box(n, field=lambda x, y, z: float("nan") if x > 0.2 else 0.5), "field-nan.vtu")
write(box(n, field=lambda x, y, z: 0.7), "field-constant.vtu")
# duplicate GlobalCellIds (ids that collide)
dup = box(n)
ids = vtk.vtkIdTypeArray()
ids.SetName("GlobalCellIds")
for c in range(dup.GetNumberOfCells()):
    ids.InsertNextValue(c // 2)
dup.GetCellData().SetGlobalIds(ids)
write(dup, "duplicate-ids.vtu")

# .pvtu: two pieces (good), a missing piece, a piece listed twice, pieces disagreeing on components
def pieces(name, sources, components=(1, 1)):
    for k, comps in enumerate(components):
        g = box(n, shift=(k * 1.0, 0, 0))
        if comps != 1:
            a = vtk.vtkDoubleArray()
            a.SetName("f")
            a.SetNumberOfComponents(comps)
            for i in range(g.GetNumberOfPoints()):
                a.InsertNextTuple([0.5] * comps)
            g.GetPointData().RemoveArray("f")
            g.GetPointData().AddArray(a)
        write(g, f"{name}_{k}.vtu")
    with open(os.path.join(out, name + ".pvtu"), "w") as fh:
        fh.write('<?xml version="1.0"?>\n<VTKFile type="PUnstructuredGrid" version="0.1" byte_order="LittleEndian" '
                 'header_type="UInt64">\n<PUnstructuredGrid GhostLevel="0">\n<PPointData>\n'
                 '<PDataArray type="Float64" Name="f"/>\n</PPointData>\n<PPoints>\n'
                 '<PDataArray type="Float64" Name="Points" NumberOfComponents="3"/>\n</PPoints>\n')
        for s in sources:
            fh.write(f'<Piece Source="{s}"/>\n')
        fh.write('</PUnstructuredGrid>\n</VTKFile>\n')


pieces("two-pieces", ["two-pieces_0.vtu", "two-pieces_1.vtu"])
pieces("missing-piece", ["missing-piece_0.vtu", "missing-piece_9.vtu"])
pieces("piece-twice", ["piece-twice_0.vtu", "piece-twice_0.vtu"])
pieces("components", ["components_0.vtu", "components_1.vtu"], components=(1, 3))
# a piece whose bytes are cut short: rank 1 fails while rank 0 reads its piece
pieces("corrupt-piece", ["corrupt-piece_0.vtu", "corrupt-piece_1.vtu"])
with open(os.path.join(out, "corrupt-piece_1.vtu"), "r+b") as fh:
    fh.truncate(os.path.getsize(os.path.join(out, "corrupt-piece_1.vtu")) // 2)
with open(os.path.join(out, "truncated.pvtu"), "w") as fh:
    fh.write('<?xml version="1.0"?>\n<VTKFile type="PUnstructuredGrid" version="0.1">\n<PUnstructuredGrid>\n<Pie')

# legacy .vtk: a good one, a truncated one, garbage, wrong counts
w = vtk.vtkUnstructuredGridWriter()
w.SetFileName(os.path.join(out, "box.vtk"))
w.SetInputData(base)
w.Write()
text = open(os.path.join(out, "box.vtk")).read()
open(os.path.join(out, "truncated.vtk"), "w").write(text[: len(text) // 2])
open(os.path.join(out, "garbage.vtk"), "wb").write(bytes((i * 73 + 11) % 256 for i in range(4096)))
open(os.path.join(out, "wrong-count.vtk"), "w").write(text.replace("POINTS %d" % base.GetNumberOfPoints(),
                                                                    "POINTS %d" % (base.GetNumberOfPoints() * 3), 1))
# Exodus-named files: garbage, empty, a NetCDF magic with nothing behind it
open(os.path.join(out, "garbage.exo"), "wb").write(bytes((i * 37 + 5) % 256 for i in range(8192)))
open(os.path.join(out, "empty.exo"), "wb").close()
open(os.path.join(out, "magic-only.exo"), "wb").write(b"CDF\x01" + bytes(60))
