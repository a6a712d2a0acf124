#!/usr/bin/python3
"""A generated benchmark mesh of about TETS tetrahedra, vectorised (numpy): the unit box of N^3 cubes
split into 6 tets each (N = round((TETS / 6)^(1/3))), point field "f" = the two Gaussian blobs of
scripts/make-test-mesh.py (the same field and box, so scenes/generated_blobs.json's camera and
transfer function fit). Written uncompressed (appended raw binary). Usage: make_tet_box.py OUT.vtu TETS"""
import sys

import numpy as np
import vtk
from vtk.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray

out, tets = sys.argv[1], float(sys.argv[2])
n = max(1, int(round((tets / 6) ** (1 / 3))))
g = np.arange(n + 1, dtype=np.float32) / n - 0.5
z, y, x = np.meshgrid(g, g, g, indexing="ij")  # point (i, j, k) at (k * (n + 1) + j) * (n + 1) + i
pts = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
f = (np.exp(-30 * ((pts[:, 0] - 0.15) ** 2 + pts[:, 1] ** 2 + pts[:, 2] ** 2)) +
     0.7 * np.exp(-50 * ((pts[:, 0] + 0.2) ** 2 + (pts[:, 1] - 0.1) ** 2 + (pts[:, 2] + 0.1) ** 2))).astype(np.float32)
k, j, i = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
idx = lambda di, dj, dk: (((k + dk) * (n + 1) + (j + dj)) * (n + 1) + (i + di)).ravel().astype(np.int64)
a, b, c, d = idx(0, 0, 0), idx(1, 0, 0), idx(1, 1, 0), idx(0, 1, 0)
e, ff, gg, h = idx(0, 0, 1), idx(1, 0, 1), idx(1, 1, 1), idx(0, 1, 1)
del i, j, k
conn = np.stack([np.stack(t, axis=1) for t in ((a, b, c, gg), (a, c, d, gg), (a, d, h, gg), (a, h, e, gg),
                                              (a, e, ff, gg), (a, ff, b, gg))], axis=1).reshape(-1, 4)
del a, b, c, d, e, ff, gg, h
cells = conn.shape[0]
cell_array = vtk.vtkCellArray()
offsets = np.arange(0, 4 * cells + 1, 4, dtype=np.int64)
cell_array.SetData(numpy_to_vtkIdTypeArray(offsets, deep=True), numpy_to_vtkIdTypeArray(conn.ravel(), deep=True))
del conn, offsets
grid = vtk.vtkUnstructuredGrid()
points = vtk.vtkPoints()
points.SetData(numpy_to_vtk(pts, deep=True))
grid.SetPoints(points)
fa = numpy_to_vtk(f, deep=True)
fa.SetName("f")
grid.GetPointData().AddArray(fa)
grid.SetCells(vtk.VTK_TETRA, cell_array)
w = vtk.vtkXMLUnstructuredGridWriter()
w.SetFileName(out)
w.SetInputData(grid)
w.SetDataModeToAppended()
w.EncodeAppendedDataOff()
w.SetCompressorTypeToNone()
w.SetHeaderTypeToUInt64()
if not w.Write():
    raise SystemExit(f"make_tet_box.py: cannot write {out}")
print(f"{out}: {cells} tets ({n}^3 cubes x 6), {pts.shape[0]} points")
