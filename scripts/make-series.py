#!/usr/bin/python3
"""A time series of STEPS copies of one .vtu with a modified field, as a .pvd (for
scripts/bench-series.sh): step k keeps the mesh's points and cells (written the same way, so their
stored bytes are equal) and has the point array FIELD scaled by 1 + 0.25 k and shifted by
0.05 k sin(x). Only FIELD is kept.

usage: make-series.py MESH.vtu FIELD OUT_DIR [STEPS]  ->  OUT_DIR/series.pvd, OUT_DIR/step_K.vtu
"""
import os
import sys

import numpy
import vtk
from vtkmodules.util import numpy_support


def main():
    mesh, field, out = sys.argv[1], sys.argv[2], sys.argv[3]
    steps = int(sys.argv[4]) if len(sys.argv) > 4 else 3
    os.makedirs(out, exist_ok=True)
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(mesh)
    reader.Update()
    grid = reader.GetOutput()
    source = grid.GetPointData().GetArray(field)
    if source is None:
        sys.exit("make-series.py: %s has no point array %s" % (mesh, field))
    values = numpy_support.vtk_to_numpy(source).astype("float32")
    x = numpy_support.vtk_to_numpy(grid.GetPoints().GetData())[:, 0]
    entries = []
    for k in range(steps):
        step = vtk.vtkUnstructuredGrid()
        step.SetPoints(grid.GetPoints())
        step.SetCells(grid.GetCellTypesArray(), grid.GetCells())
        shift = 0.05 * k * numpy.sin(x)
        scaled = values * (1 + 0.25 * k) + (shift[:, None] if values.ndim == 2 else shift)
        array = numpy_support.numpy_to_vtk(scaled.astype("float32"), deep=1)
        array.SetName(field)
        step.GetPointData().AddArray(array)
        name = "step_%d.vtu" % k
        writer = vtk.vtkXMLUnstructuredGridWriter()
        writer.SetFileName(os.path.join(out, name))
        writer.SetInputData(step)
        writer.SetDataModeToAppended()
        writer.EncodeAppendedDataOff()
        writer.SetCompressorTypeToNone()
        writer.Write()
        entries.append('  <DataSet timestep="%g" part="0" file="%s"/>' % (k, name))
    with open(os.path.join(out, "series.pvd"), "w") as f:
        f.write('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n<Collection>\n')
        f.write("\n".join(entries) + "\n</Collection>\n</VTKFile>\n")


if __name__ == "__main__":
    main()
