"""Renders a pbvr scene with ParaView (run by pvbatch under mpirun; scripts/bench-vs-paraview.sh):
projected tetrahedra (ParaView's default unstructured volume mapper), IceT compositing, from a
partitioned .pvtu (one piece per rank). Writes the image and a JSON of its times:
read_first_frame_seconds (reader made -> first frame rendered: read, tetrahedralize, redistribute,
first sort and projection) and the steady frame seconds (each later frame; the camera is marked
modified so that every frame sorts and projects again, as a new view would).
PV_DATA_PARTITIONS=1 (environment) sets the representation's UseDataPartitions: the pieces are
composited in their own order (their bounding boxes sorted along the view) instead of being
redistributed first by vtkRedistributeDataSetFilter, which crashes in 5.11 on several meshes; the
pieces must then be disjoint convex regions (make_tet_box.py's slabs, pbvr partition's boxes).
A `preset` colour map is read from pbvr's own copy of ParaView's presets (share/pbvr/presets/); with
`color_field` the colour comes from that array (ParaView's UseSeparateOpacityArray: opacity from
`field`), its map spanning `color_range` or the colour array's range.

The transfer function is pbvr's model (docs/scene.md): the opacity curve alpha(s) with honoured
midpoints, range-mapped, resampled densely and converted to VTK's attenuation semantics
(a / d_vtk = tau = -ln(1 - alpha) / d, environment notes: "Traps"); colours as the scene's points.
Usage: pvbatch pv_frame.py SCENE.json PIECES.pvtu OUT.png TIMES.json [FRAMES]"""
import glob
import json
import math
import os
import sys
import time

t_script = time.time()
from paraview.simple import (ColorBy, GetColorTransferFunction, GetOpacityTransferFunction, Render,  # noqa: E402
                             SaveScreenshot, Show, XMLPartitionedUnstructuredGridReader, CreateView)

scene_path, pvtu, out_png, out_json = sys.argv[1:5]
frames = int(sys.argv[5]) if len(sys.argv) > 5 else 6
scene = json.load(open(scene_path))
tf = scene["transfer_function"]
field, component = scene["field"], scene.get("component")
color_field = scene.get("color_field")
if scene.get("color_component") is not None:
    raise SystemExit("pv_frame.py: color_component is not supported")
if "preset" in tf:  # the colour map by ParaView's name (a file preset is not supported here)
    name = tf["preset"] if isinstance(tf["preset"], str) else tf["preset"].get("name")
    here = os.path.dirname(os.path.abspath(__file__))
    for f in glob.glob(os.path.join(here, "..", "..", "share", "pbvr", "presets", "*.json")):
        p = json.load(open(f))
        p = p[0] if isinstance(p, list) else p
        if p.get("Name") == name:
            tf = dict({k: p[k] for k in ("RGBPoints", "ColorSpace") if k in p}, **tf)
            break
    else:
        raise SystemExit(f"pv_frame.py: preset {name!r} not found in share/pbvr/presets/")
img = scene.get("image", {})
width, height = int(img.get("width", 512)), int(img.get("height", 512))
background = img.get("background", [0, 0, 0])
SAMPLES = 2048  # opacity samples over the range (-ln(1 - alpha) is not linear between control points)


def opacity_at(points, x):
    """pbvr's alpha(x) of ParaView-style points [x, alpha, midpoint, sharpness]*, clamped at the ends."""
    xs, al, mid = points[0::4], points[1::4], points[2::4]
    if x <= xs[0]:
        return al[0]
    for i in range(len(xs) - 1):
        x0, x1 = xs[i], xs[i + 1]
        if x <= x1:
            if x1 <= x0:
                return al[i + 1]
            xm = x0 + mid[i] * (x1 - x0)
            am = 0.5 * (al[i] + al[i + 1])
            if x <= xm:
                return al[i] + (am - al[i]) * ((x - x0) / (xm - x0) if xm > x0 else 1.0)
            return am + (al[i + 1] - am) * ((x - xm) / (x1 - xm) if x1 > xm else 1.0)
    return al[-1]


t0 = time.time()
reader = XMLPartitionedUnstructuredGridReader(FileName=[pvtu])
reader.PointArrayStatus = [field] + ([color_field] if color_field else [])
view = CreateView("RenderView")
view.ViewSize = [width, height]
view.OrientationAxesVisibility = 0
try:
    view.UseColorPaletteForBackground = 0
except AttributeError:
    pass
view.Background = background
disp = Show(reader, view)
vector = component is not None
if vector and component != "magnitude":
    raise SystemExit("pv_frame.py: only scalar fields and 'magnitude' are supported")
disp.Representation = "Volume"
disp.SelectMapper = "Projected tetra"
if os.environ.get("PV_DATA_PARTITIONS") == "1":
    disp.UseDataPartitions = 1
reader.UpdatePipeline()
arr = reader.PointData[field]
lo, hi = (tf["range"] if "range" in tf else arr.GetRange(-1 if vector else 0))
if color_field:
    ColorBy(disp, ("POINTS", color_field))
    disp.UseSeparateOpacityArray = 1
    disp.OpacityArrayName = ["POINTS", field]
    if vector:
        disp.OpacityComponent = "Magnitude"
    clo, chi = tf.get("color_range") or reader.PointData[color_field].GetRange(0)
else:
    ColorBy(disp, ("POINTS", field, "Magnitude") if vector else ("POINTS", field))
    clo, chi = lo, hi

# Colours: the scene's RGB points, their x span mapped onto [lo, hi] (ParaView's Rescale).
rgb = tf["RGBPoints"]
cx = rgb[0::4]
cmap = lambda x: clo + (x - cx[0]) * (chi - clo) / (cx[-1] - cx[0]) if cx[-1] > cx[0] else clo
lut = GetColorTransferFunction(color_field or field)
lut.AutomaticRescaleRangeMode = "Never"
if vector:
    lut.VectorMode = "Magnitude"
lut.ColorSpace = tf.get("ColorSpace", "RGB")
lut.RGBPoints = sum(([cmap(rgb[4 * i]), rgb[4 * i + 1], rgb[4 * i + 2], rgb[4 * i + 3]] for i in range(len(cx))), [])

# Opacity: tau(s) = -ln(1 - alpha(s)) / d on a dense grid (with every control point and midpoint knot),
# handed over as attenuation a = tau * d_vtk; d_vtk keeps a <= 1.
pts = tf["Points"]
ox = pts[0::4]
d = float(tf.get("unit_distance", 1.0))
attenuation = tf.get("opacity_semantics", "opacity") == "attenuation"
omap = lambda x: lo + (x - ox[0]) * (hi - lo) / (ox[-1] - ox[0]) if ox[-1] > ox[0] else lo
knots = set(ox) | {ox[i] + pts[4 * i + 2] * (ox[i + 1] - ox[i]) for i in range(len(ox) - 1)}
knots |= {ox[0] + (ox[-1] - ox[0]) * k / SAMPLES for k in range(SAMPLES + 1)}
xs = sorted(knots)
taus = []
for x in xs:
    a = opacity_at(pts, x)
    taus.append(a / d if attenuation else -math.log(1.0 - min(a, 1.0 - 1e-6)) / d)
d_vtk = 1.0 / max(1.0, max(taus))
pwf = GetOpacityTransferFunction(field)
# the opacity function rescales with the colour map (AutomaticRescaleRangeMode "Never" above)
pwf.Points = sum(([omap(x), t * d_vtk, 0.5, 0.0] for x, t in zip(xs, taus)), [])
disp.ScalarOpacityFunction = pwf
disp.ScalarOpacityUnitDistance = d_vtk


def set_camera():
    cam = scene["camera"]
    view.CameraPosition = cam["position"]
    view.CameraFocalPoint = cam["focal_point"]
    view.CameraViewUp = cam.get("view_up", [0, 0, 1])
    view.CameraViewAngle = cam.get("view_angle", 30)
    view.CameraParallelProjection = 0


set_camera()
Render(view)  # pulls the pipeline and resets the camera: set it again (environment notes)
first = time.time() - t0
set_camera()
Render(view)
steady = []
for _ in range(frames):
    view.GetActiveCamera().Modified()
    t = time.time()
    Render(view)
    steady.append(time.time() - t)
SaveScreenshot(out_png, view, ImageResolution=[width, height], TransparentBackground=0)
steady.sort()
json.dump({"data_partitions": os.environ.get("PV_DATA_PARTITIONS") == "1", "read_first_frame_seconds": first, "steady_frame_seconds": steady[len(steady) // 2],
           "steady_frames": steady, "opacity_samples": len(xs), "unit_distance_vtk": d_vtk,
           "range": [lo, hi], "script_seconds": time.time() - t_script}, open(out_json, "w"), indent=1)
print(f"pvbatch: read+first {first:.3f} s, steady {steady[len(steady) // 2]:.4f} s -> {out_png}")
