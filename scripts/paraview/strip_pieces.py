"""Rewrites the pieces of a `pbvr partition` .pvtu for ParaView 5.11's pvbatch: only the named point
array (the int64 GlobalCellIds cell array makes 5.11's redistribution for ordered compositing crash
in vtkExtractCells), written by VTK's own XML writers so that index and pieces declare the same types.
Usage: /usr/bin/python3 strip_pieces.py IN.pvtu OUT.pvtu ARRAY"""
import os
import sys

import vtk
import xml.etree.ElementTree as ET

src, dst, array = sys.argv[1:4]
names = [p.get("Source") for p in ET.parse(src).getroot().iter("Piece")]
base = os.path.splitext(os.path.basename(dst))[0]
out_dir = os.path.dirname(os.path.abspath(dst))
for i, name in enumerate(names):
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(os.path.join(os.path.dirname(os.path.abspath(src)), name))
    r.Update()
    g = vtk.vtkUnstructuredGrid()
    g.ShallowCopy(r.GetOutput())
    g.SetFieldData(vtk.vtkFieldData())  # (no field data: the pieces hold the mesh and one array)
    pd, cd = g.GetPointData(), g.GetCellData()
    for k in reversed(range(pd.GetNumberOfArrays())):
        if pd.GetArrayName(k) != array:
            pd.RemoveArray(k)
    for k in reversed(range(cd.GetNumberOfArrays())):
        cd.RemoveArray(k)
    w = vtk.vtkXMLUnstructuredGridWriter()
    w.SetFileName(os.path.join(out_dir, f"{base}_{i}.vtu"))
    w.SetInputData(g)
    w.SetDataModeToAppended()
    w.EncodeAppendedDataOff()
    w.SetHeaderTypeToUInt64()
    w.SetCompressorTypeToNone()
    w.Write()
    if i == 0:
        proto = g
# The index, declaring the types the pieces were written with.
a = proto.GetPointData().GetArray(array)
vtk_type = {vtk.VTK_FLOAT: "Float32", vtk.VTK_DOUBLE: "Float64"}
with open(dst, "w") as f:
    f.write('<?xml version="1.0"?>\n<VTKFile type="PUnstructuredGrid" version="1.0" byte_order="LittleEndian" '
            'header_type="UInt64">\n  <PUnstructuredGrid GhostLevel="0">\n    <PPointData>\n'
            f'      <PDataArray type="{vtk_type[a.GetDataType()]}" Name="{array}" '
            f'NumberOfComponents="{a.GetNumberOfComponents()}"/>\n    </PPointData>\n    <PPoints>\n'
            f'      <PDataArray type="{vtk_type[proto.GetPoints().GetDataType()]}" Name="Points" '
            'NumberOfComponents="3"/>\n    </PPoints>\n')
    for i in range(len(names)):
        f.write(f'    <Piece Source="{base}_{i}.vtu"/>\n')
    f.write("  </PUnstructuredGrid>\n</VTKFile>\n")
