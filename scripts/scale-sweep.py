#!/usr/bin/python3
"""The scale-invariance sweep (issue 20, item 2) as a table, for any pbvr binary:

    scripts/scale-sweep.py [--pbvr build/pbvr] [--dir DIR]

Renders the unit scene of tests/test_scale_invariance.cpp (a [0,1]^3 mixed-cell mesh, linear field,
64x64, 16 passes, seed 4242) and its variants: the mesh and camera translated by t (for t > 1e6 the
mesh also scaled to extent t/1e6, so that double resolves it), scaled by s with unit_distance and
camera (perspective and parallel), and the field scaled by f with the range; prints E (eq. 17,
`pbvr compare`) of each against the unit render, with the noise E of a second seed. A failed render
shows its exit code. Needs VTK's Python (python3-vtk9)."""
import argparse, json, os, subprocess, sys, tempfile

import vtk

TIMEOUT_S = 60
DECADES = [1e-30, 1e-20, 1e-10, 1e10, 1e20, 1e30]


def unit_grid():
    """[0,1]^3 in 3^3 cubes: hexahedra and tetrahedra alternating (VTK node order)."""
    pts = vtk.vtkPoints()
    pts.SetDataTypeToDouble()
    n = 3
    idx = {}
    for k in range(n + 1):
        for j in range(n + 1):
            for i in range(n + 1):
                idx[(i, j, k)] = pts.InsertNextPoint(i / n, j / n, k / n)
    grid = vtk.vtkUnstructuredGrid()
    grid.SetPoints(pts)
    for k in range(n):
        for j in range(n):
            for i in range(n):
                c = [idx[(i + a, j + b, k + e)] for (a, b, e) in
                     [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]]
                if (i + j + k) % 2 == 0:
                    ids = vtk.vtkIdList()
                    for p in c:
                        ids.InsertNextId(p)
                    grid.InsertNextCell(vtk.VTK_HEXAHEDRON, ids)
                else:
                    for t in [(0, 1, 3, 4), (1, 2, 3, 6), (1, 4, 5, 6), (3, 4, 6, 7), (1, 3, 4, 6)]:
                        ids = vtk.vtkIdList()
                        for q in t:
                            ids.InsertNextId(c[q])
                        grid.InsertNextCell(vtk.VTK_TETRA, ids)
    return grid


def write_variant(path, scale, shift, field_scale):
    grid = unit_grid()
    pts = grid.GetPoints()
    f = vtk.vtkDoubleArray()
    f.SetName("f")
    for p in range(pts.GetNumberOfPoints()):
        x = pts.GetPoint(p)
        f.InsertNextValue(field_scale * (0.15 + 0.5 * x[0] + 0.25 * x[1] + 0.1 * x[2]))
        pts.SetPoint(p, [scale * c + shift for c in x])
    grid.GetPointData().AddArray(f)
    w = vtk.vtkXMLUnstructuredGridWriter()
    w.SetInputData(grid)
    w.SetFileName(path)
    w.Write()


def scene(scale, shift, field_scale, parallel, seed):
    at = lambda x: scale * x + shift
    return {"mesh": "mesh.vtu", "field": "f",
            "image": {"width": 64, "height": 64, "background": [0.1, 0.1, 0.15]},
            "camera": {"position": [at(1.4), at(1.1), at(2.9)], "focal_point": [at(0.5)] * 3,
                       "view_up": [0, 1, 0], "view_angle": 30, "parallel_projection": parallel,
                       "parallel_scale": 0.75 * scale},
            "transfer_function": {"RGBPoints": [0, 0.1, 0.2, 0.9, 0.5, 0.9, 0.9, 0.9, 1, 0.9, 0.1, 0.1],
                                  "Points": [0, 0.1, 0.5, 0, 0.6, 0.5, 0.5, 0, 1, 0.9, 0.5, 0],
                                  "unit_distance": 0.2 * scale, "range": [0.0, field_scale]},
            "render": {"passes": 16, "seed": seed}}


def render(pbvr, root, name, scale=1.0, shift=0.0, field_scale=1.0, parallel=False, seed=4242):
    d = os.path.join(root, name)
    os.makedirs(d, exist_ok=True)
    write_variant(os.path.join(d, "mesh.vtu"), scale, shift, field_scale)
    with open(os.path.join(d, "scene.json"), "w") as s:
        json.dump(scene(scale, shift, field_scale, parallel, seed), s)
    try:
        r = subprocess.run([pbvr, "render", os.path.join(d, "scene.json"), "-o", os.path.join(d, "out.exr")],
                           capture_output=True, text=True, timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return None, 124, [f"killed after {TIMEOUT_S} s (runaway work)"]
    return os.path.join(d, "out.exr"), r.returncode, r.stderr.strip().splitlines()[-1:] if r.returncode else []


def compare(pbvr, a, b):
    r = subprocess.run([pbvr, "compare", a, b], capture_output=True, text=True)
    return float(r.stdout.split()[1]) if r.returncode == 0 else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pbvr", default=os.path.join(os.path.dirname(__file__), "..", "build", "pbvr"))
    ap.add_argument("--dir", default=None)
    ap.add_argument("--factors", default=None, help="comma-separated factors (default: the decades 1e-30 .. 1e30)")
    a = ap.parse_args()
    factors = [float(x) for x in a.factors.split(",")] if a.factors else DECADES
    root = a.dir or tempfile.mkdtemp(prefix="pbvr-scale-sweep-")
    unit, rc, _ = render(a.pbvr, root, "unit")
    unit_par, _, _ = render(a.pbvr, root, "unit-parallel", parallel=True)
    other, _, _ = render(a.pbvr, root, "unit-seed2", seed=4243)
    if rc:
        sys.exit("unit render failed")
    print(f"noise E (unit, other seed) {compare(a.pbvr, unit, other):.4f}")
    print(f"{'kind':<16} {'factor':<8} {'E':>10}  note")
    for f in factors:
        for kind, kw, ref in [("scale", dict(scale=f), unit), ("scale-parallel", dict(scale=f, parallel=True), unit_par),
                              ("field", dict(field_scale=f), unit),
                              ("translate", dict(shift=f, scale=max(1.0, f * 1e-6)), unit)]:
            out, rc, err = render(a.pbvr, root, f"{kind}-{f:g}", **kw)
            e = compare(a.pbvr, ref, out) if rc == 0 else float("nan")
            note = f"exit {rc}: {(err or [''])[0][:90]}" if rc else ""
            print(f"{kind:<16} {f:<8g} {e:>10.6f}  {note}")


if __name__ == "__main__":
    main()
