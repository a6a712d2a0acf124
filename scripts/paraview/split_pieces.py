#!/usr/bin/python3
"""Splits a mesh into PIECES slabs for ParaView 5.11's pvbatch (scripts/bench-vs-paraview.sh): the
cells are cut at quantiles of their centres along the longest axis of the bounds, so each piece is a
slab (convex up to the cells that straddle a cut) with as many cells as the others. ParaView's
ordered compositing with UseDataPartitions (pv_frame.py) sorts the pieces by their bounding boxes
and needs such disjoint pieces; redistributing them itself (vtkRedistributeDataSetFilter) crashes in
5.11 on several meshes. The pieces hold only the named point arrays (no cell arrays: the int64
GlobalCellIds of `pbvr partition` made that redistribution crash in vtkExtractCells), written by
VTK's own XML writer so that index and pieces declare the same types.
Usage: /usr/bin/python3 split_pieces.py MESH OUT.pvtu PIECES ARRAY [ARRAY ...]"""
import os
import sys

import numpy as np
import vtk
from vtk.util.numpy_support import vtk_to_numpy

mesh, dst, pieces, arrays = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4:]
ext = os.path.splitext(mesh)[1]
r = {".vtu": vtk.vtkXMLUnstructuredGridReader, ".pvtu": vtk.vtkXMLPUnstructuredGridReader,
     ".vtk": vtk.vtkUnstructuredGridReader}.get(ext)
if r is None:
    raise SystemExit(f"split_pieces.py: {mesh}: only .vtu, .pvtu and .vtk are supported")
r = r()
r.SetFileName(mesh)
r.Update()
g = vtk.vtkUnstructuredGrid()
g.ShallowCopy(r.GetOutput())
g.SetFieldData(vtk.vtkFieldData())
pd, cd = g.GetPointData(), g.GetCellData()
missing = [a for a in arrays if pd.GetArray(a) is None]
if missing:
    raise SystemExit(f"split_pieces.py: {mesh}: no point array {missing} (cell arrays are not supported)")
for k in reversed(range(pd.GetNumberOfArrays())):
    if pd.GetArrayName(k) not in arrays:
        pd.RemoveArray(k)
for k in reversed(range(cd.GetNumberOfArrays())):
    cd.RemoveArray(k)
centres = vtk.vtkCellCenters()
centres.SetInputData(g)
centres.VertexCellsOff()
centres.Update()
c = vtk_to_numpy(centres.GetOutput().GetPoints().GetData())
b = np.array(g.GetBounds()).reshape(3, 2)
axis = int(np.argmax(b[:, 1] - b[:, 0]))
order = np.argsort(c[:, axis], kind="stable")
base = os.path.splitext(os.path.basename(dst))[0]
out_dir = os.path.dirname(os.path.abspath(dst))
n = len(order)
for i in range(pieces):
    ids = vtk.vtkIdList()
    sel = np.sort(order[n * i // pieces:n * (i + 1) // pieces]).astype(np.int64)
    ids.SetNumberOfIds(len(sel))
    for k, v in enumerate(sel):  # (vtkIdList has no numpy view in 9.1)
        ids.SetId(k, int(v))
    ex = vtk.vtkExtractCells()
    ex.SetInputData(g)
    ex.SetCellList(ids)
    ex.Update()
    w = vtk.vtkXMLUnstructuredGridWriter()
    w.SetFileName(os.path.join(out_dir, f"{base}_{i}.vtu"))
    w.SetInputData(ex.GetOutput())
    w.SetDataModeToAppended()
    w.EncodeAppendedDataOff()
    w.SetHeaderTypeToUInt64()
    w.SetCompressorTypeToNone()
    if not w.Write():
        raise SystemExit(f"split_pieces.py: cannot write piece {i} of {dst}")
    if i == 0:
        proto = ex.GetOutput()
vtk_type = {vtk.VTK_FLOAT: "Float32", vtk.VTK_DOUBLE: "Float64"}
with open(dst, "w") as f:
    f.write('<?xml version="1.0"?>\n<VTKFile type="PUnstructuredGrid" version="1.0" byte_order="LittleEndian" '
            'header_type="UInt64">\n  <PUnstructuredGrid GhostLevel="0">\n    <PPointData>\n')
    for a in arrays:
        arr = proto.GetPointData().GetArray(a)
        f.write(f'      <PDataArray type="{vtk_type[arr.GetDataType()]}" Name="{a}" '
                f'NumberOfComponents="{arr.GetNumberOfComponents()}"/>\n')
    f.write('    </PPointData>\n    <PPoints>\n'
            f'      <PDataArray type="{vtk_type[proto.GetPoints().GetDataType()]}" Name="Points" '
            'NumberOfComponents="3"/>\n    </PPoints>\n')
    for i in range(pieces):
        f.write(f'    <Piece Source="{base}_{i}.vtu"/>\n')
    f.write("  </PUnstructuredGrid>\n</VTKFile>\n")
print(f"{dst}: {n} cells in {pieces} slabs along axis {'xyz'[axis]}")
