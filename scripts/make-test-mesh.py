#!/usr/bin/python3
"""Writes a generated benchmark mesh: a box of N^3 cubes split into 6 tets each (N = 24: 82,944 tets)
with point field "f" = two Gaussian blobs. Usage: make-test-mesh.py OUT.vtu [N]"""
import math
import sys

import vtk

n = int(sys.argv[2]) if len(sys.argv) > 2 else 24
pts = vtk.vtkPoints()
f = vtk.vtkFloatArray()
f.SetName("f")
idx = lambda i, j, k: (k * (n + 1) + j) * (n + 1) + i
for k in range(n + 1):
    for j in range(n + 1):
        for i in range(n + 1):
            x, y, z = i / n - 0.5, j / n - 0.5, k / n - 0.5
            pts.InsertNextPoint(x, y, z)
            f.InsertNextValue(math.exp(-30 * ((x - 0.15) ** 2 + y * y + z * z)) +
                              0.7 * math.exp(-50 * ((x + 0.2) ** 2 + (y - 0.1) ** 2 + (z + 0.1) ** 2)))
grid = vtk.vtkUnstructuredGrid()
grid.SetPoints(pts)
grid.GetPointData().AddArray(f)
for k in range(n):
    for j in range(n):
        for i in range(n):
            a, b, c, d = idx(i, j, k), idx(i + 1, j, k), idx(i + 1, j + 1, k), idx(i, j + 1, k)
            e, ff, g, h = idx(i, j, k + 1), idx(i + 1, j, k + 1), idx(i + 1, j + 1, k + 1), idx(i, j + 1, k + 1)
            for t in ((a, b, c, g), (a, c, d, g), (a, d, h, g), (a, h, e, g), (a, e, ff, g), (a, ff, b, g)):
                ids = vtk.vtkIdList()
                for p in t:
                    ids.InsertNextId(p)
                grid.InsertNextCell(vtk.VTK_TETRA, ids)
w = vtk.vtkXMLUnstructuredGridWriter()
w.SetFileName(sys.argv[1])
w.SetInputData(grid)
w.SetDataModeToAppended()
w.EncodeAppendedDataOff()
w.Write()
