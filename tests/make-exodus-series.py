#!/usr/bin/python3
"""Writes a 3-step Exodus II file of two element blocks (hexahedra and tetrahedra, one mesh) with a
nodal field that changes with time, and each step again as a .vtu read back from the Exodus file
(vtkExodusIIReader, blocks appended in order): the references of tests/test_time_series.cpp.

usage: make-exodus-series.py OUT_DIR   ->  OUT_DIR/series.e, OUT_DIR/step_K.vtu (K = 0, 1, 2)
"""
import math
import os
import sys

import vtk
from vtkmodules.util.vtkAlgorithm import VTKPythonAlgorithmBase

TIMES = [0.0, 0.5, 1.25]
N = 4  # points per side of the box


def point_id(i, j, k):
    return i + N * (j + N * k)


def make_grid():
    grid = vtk.vtkUnstructuredGrid()
    pts = vtk.vtkPoints()
    pts.SetDataTypeToDouble()
    for k in range(N):
        for j in range(N):
            for i in range(N):
                pts.InsertNextPoint(i / (N - 1) - 0.5, j / (N - 1) - 0.5, 0.6 * (k / (N - 1) - 0.5))
    grid.SetPoints(pts)
    for k in range(N - 1):
        for j in range(N - 1):
            for i in range(N - 1):
                c = [point_id(i, j, k), point_id(i + 1, j, k), point_id(i + 1, j + 1, k), point_id(i, j + 1, k),
                     point_id(i, j, k + 1), point_id(i + 1, j, k + 1), point_id(i + 1, j + 1, k + 1),
                     point_id(i, j + 1, k + 1)]
                if i == 0:  # the first column of cubes as 5 tets each: a second element block
                    for t in ([0, 1, 3, 4], [1, 2, 3, 6], [1, 4, 5, 6], [3, 4, 6, 7], [1, 3, 4, 6]):
                        grid.InsertNextCell(vtk.VTK_TETRA, 4, [c[n] for n in t])
                else:
                    grid.InsertNextCell(vtk.VTK_HEXAHEDRON, 8, c)
    return grid


class TemporalSource(VTKPythonAlgorithmBase):
    """The grid with field f(x, t) = sin(3x + t) + y t, at the requested time."""

    def __init__(self, grid):
        VTKPythonAlgorithmBase.__init__(self, nInputPorts=0, nOutputPorts=1, outputType='vtkUnstructuredGrid')
        self.grid = grid

    def RequestInformation(self, request, inInfo, outInfo):
        info = outInfo.GetInformationObject(0)
        sddp = vtk.vtkStreamingDemandDrivenPipeline
        info.Set(sddp.TIME_STEPS(), TIMES, len(TIMES))
        info.Set(sddp.TIME_RANGE(), [TIMES[0], TIMES[-1]], 2)
        return 1

    def RequestData(self, request, inInfo, outInfo):
        info = outInfo.GetInformationObject(0)
        sddp = vtk.vtkStreamingDemandDrivenPipeline
        t = info.Get(sddp.UPDATE_TIME_STEP()) if info.Has(sddp.UPDATE_TIME_STEP()) else TIMES[0]
        out = vtk.vtkUnstructuredGrid.GetData(outInfo)
        out.ShallowCopy(self.grid)
        f = vtk.vtkDoubleArray()
        f.SetName("f")
        for p in range(self.grid.GetNumberOfPoints()):
            x, y, _ = self.grid.GetPoint(p)
            f.InsertNextValue(math.sin(3 * x + t) + y * t)
        out.GetPointData().AddArray(f)
        ids = vtk.vtkIntArray()
        ids.SetName("ObjectId")
        for c in range(out.GetNumberOfCells()):
            ids.InsertNextValue(1 if out.GetCellType(c) == vtk.VTK_HEXAHEDRON else 2)
        out.GetCellData().AddArray(ids)
        return 1


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    exo = os.path.join(out, "series.e")
    source = TemporalSource(make_grid())
    writer = vtk.vtkExodusIIWriter()
    writer.SetFileName(exo)
    writer.SetInputConnection(source.GetOutputPort())
    writer.WriteAllTimeStepsOn()
    writer.Write()
    reader = vtk.vtkExodusIIReader()
    reader.SetFileName(exo)
    reader.UpdateInformation()
    reader.SetAllArrayStatus(vtk.vtkExodusIIReader.NODAL, 1)
    assert reader.GetNumberOfTimeSteps() == len(TIMES), reader.GetNumberOfTimeSteps()
    for k in range(len(TIMES)):
        reader.SetTimeStep(k)
        reader.Update()
        append = vtk.vtkAppendFilter()  # blocks in order, points not merged
        blocks = reader.GetOutput().GetBlock(0)
        assert blocks.GetNumberOfBlocks() == 2, blocks.GetNumberOfBlocks()
        for b in range(blocks.GetNumberOfBlocks()):
            append.AddInputData(blocks.GetBlock(b))
        append.Update()
        w = vtk.vtkXMLUnstructuredGridWriter()
        w.SetFileName(os.path.join(out, "step_%d.vtu" % k))
        w.SetInputData(append.GetOutput())
        w.Write()


if __name__ == "__main__":
    main()
