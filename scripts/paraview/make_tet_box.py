#!/usr/bin/python3
"""A generated benchmark mesh of about TETS tetrahedra as a .pvtu of PIECES .vtu pieces (default 2):
the unit box of N^3 cubes split into 6 tets each (N = round((TETS / 6)^(1/3))), point field "f" = the
two Gaussian blobs of scripts/make-test-mesh.py (the same field and box, so
scenes/generated_blobs.json's camera and transfer function fit). Piece p holds the cube layers
[N p / PIECES, N (p + 1) / PIECES) along z (slabs: disjoint, convex pieces, as ParaView's ordered
compositing with UseDataPartitions needs) and their points (a slab's boundary points repeat in its
neighbour). Written directly with numpy, one layer of cubes at a time, as uncompressed appended raw
binary (header UInt64, Int32 connectivity and offsets): memory stays at a few layers, not the mesh
(10^8 tets through VTK objects would need about 8 GB). Usage: make_tet_box.py OUT.pvtu TETS [PIECES]"""
import os
import sys

import numpy as np

out, tets = sys.argv[1], float(sys.argv[2])
pieces = int(sys.argv[3]) if len(sys.argv) > 3 else 2
if not out.endswith(".pvtu"):
    raise SystemExit("make_tet_box.py: OUT must end in .pvtu")
n = max(pieces, int(round((tets / 6) ** (1 / 3))))
if 6 * n ** 3 * 4 >= 2 ** 31:
    raise SystemExit(f"make_tet_box.py: {6 * n ** 3} tets need 64-bit offsets; at most about 8.9e7 tets per piece")
g = np.arange(n + 1, dtype=np.float64) / n - 0.5
# The 6 tets of a cube, as corners (di, dj, dk) of its 8 points: a b c d at z, e ff gg h at z + 1.
CORNERS = {"a": (0, 0, 0), "b": (1, 0, 0), "c": (1, 1, 0), "d": (0, 1, 0),
           "e": (0, 0, 1), "ff": (1, 0, 1), "gg": (1, 1, 1), "h": (0, 1, 1)}
TETS = [("a", "b", "c", "gg"), ("a", "c", "d", "gg"), ("a", "d", "h", "gg"), ("a", "h", "e", "gg"),
        ("a", "e", "ff", "gg"), ("a", "ff", "b", "gg")]


def field(x, y, z):
    return (np.exp(-30 * ((x - 0.15) ** 2 + y ** 2 + z ** 2)) +
            0.7 * np.exp(-50 * ((x + 0.2) ** 2 + (y - 0.1) ** 2 + (z + 0.1) ** 2))).astype(np.float32)


def write_piece(path, k0, k1):
    """Cube layers [k0, k1): points of layers k0 .. k1, local index (k - k0) (n+1)^2 + j (n+1) + i."""
    layer_pts, cubes = (n + 1) ** 2, n * n
    npts, ncells = (k1 - k0 + 1) * layer_pts, (k1 - k0) * cubes * 6
    y, x = np.meshgrid(g, g, indexing="ij")  # point (i, j) of a layer at j (n+1) + i
    x, y = x.ravel(), y.ravel()
    j, i = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    base = (j * (n + 1) + i).ravel().astype(np.int32)
    corner = {c: base + np.int32(dk * layer_pts + dj * (n + 1) + di) for c, (di, dj, dk) in CORNERS.items()}
    layer_conn = np.stack([np.stack([corner[c] for c in t], axis=1) for t in TETS], axis=1).reshape(-1)
    sizes = [("Points", npts * 12), ("f", npts * 4), ("connectivity", ncells * 16), ("offsets", ncells * 4),
             ("types", ncells)]
    offs, at = {}, 0
    for name, size in sizes:
        offs[name] = at
        at += 8 + size
    tmp = path + ".part"
    with open(tmp, "wb") as fo:
        fo.write(f"""<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">
  <UnstructuredGrid>
    <Piece NumberOfPoints="{npts}" NumberOfCells="{ncells}">
      <PointData Scalars="f">
        <DataArray type="Float32" Name="f" format="appended" offset="{offs['f']}"/>
      </PointData>
      <Points>
        <DataArray type="Float32" Name="Points" NumberOfComponents="3" format="appended" offset="{offs['Points']}"/>
      </Points>
      <Cells>
        <DataArray type="Int32" Name="connectivity" format="appended" offset="{offs['connectivity']}"/>
        <DataArray type="Int32" Name="offsets" format="appended" offset="{offs['offsets']}"/>
        <DataArray type="UInt8" Name="types" format="appended" offset="{offs['types']}"/>
      </Cells>
    </Piece>
  </UnstructuredGrid>
  <AppendedData encoding="raw">
   _""".encode())
        size = dict(sizes)
        fo.write(np.uint64(size["Points"]).tobytes())
        for k in range(k0, k1 + 1):
            fo.write(np.stack([x, y, np.full_like(x, g[k])], axis=1).astype(np.float32).tobytes())
        fo.write(np.uint64(size["f"]).tobytes())
        for k in range(k0, k1 + 1):
            fo.write(field(x, y, np.full_like(x, g[k])).tobytes())
        fo.write(np.uint64(size["connectivity"]).tobytes())
        for k in range(k0, k1):
            fo.write((layer_conn + np.int32((k - k0) * layer_pts)).tobytes())
        fo.write(np.uint64(size["offsets"]).tobytes())
        step = cubes * 6
        for k in range(k1 - k0):
            fo.write((np.arange(1, step + 1, dtype=np.int64) * 4 + 4 * step * k).astype(np.int32).tobytes())
        fo.write(np.uint64(size["types"]).tobytes())
        for k in range(k1 - k0):
            fo.write(np.full(step, 10, dtype=np.uint8).tobytes())  # VTK_TETRA
        fo.write(b"\n  </AppendedData>\n</VTKFile>\n")
    os.replace(tmp, path)
    return npts, ncells


stem = os.path.splitext(os.path.basename(out))[0]
folder = os.path.dirname(os.path.abspath(out))
total_cells = total_pts = 0
names = []
for p in range(pieces):
    name = f"{stem}_{p}.vtu"
    npts, ncells = write_piece(os.path.join(folder, name), n * p // pieces, n * (p + 1) // pieces)
    names.append(name)
    total_cells += ncells
    total_pts += npts
with open(out + ".part", "w") as f:
    f.write('<?xml version="1.0"?>\n<VTKFile type="PUnstructuredGrid" version="1.0" byte_order="LittleEndian" '
            'header_type="UInt64">\n  <PUnstructuredGrid GhostLevel="0">\n    <PPointData Scalars="f">\n'
            '      <PDataArray type="Float32" Name="f"/>\n    </PPointData>\n    <PPoints>\n'
            '      <PDataArray type="Float32" Name="Points" NumberOfComponents="3"/>\n    </PPoints>\n')
    for name in names:
        f.write(f'    <Piece Source="{name}"/>\n')
    f.write("  </PUnstructuredGrid>\n</VTKFile>\n")
os.replace(out + ".part", out)
print(f"{out}: {total_cells} tets ({n}^3 cubes x 6) in {pieces} pieces, {total_pts} points")
