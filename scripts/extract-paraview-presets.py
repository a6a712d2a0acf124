# Writes pbvr's built-in colour-map presets (share/pbvr/presets/) and the test table of their
# colours (tests/data/paraview_preset_samples.json) from ParaView's own compiled-in presets.
# Run by ParaView's pvbatch (needs an X server: xvfb-run):
#   PYTHONPATH=$HOME/.cache/pbvr-paraview/usr/lib/python3/dist-packages \
#   xvfb-run -a pvbatch scripts/extract-paraview-presets.py OUT_PRESET_DIR OUT_SAMPLES_JSON
# Each preset is applied to a colour transfer function as a ParaView user would
# (lut.ApplyPreset(name, True)), then its RGBPoints, ColorSpace, NanColor and the opacity points
# ParaView stores with it are written as a one-object ParaView colour-map export.
import json
import os
import sys

from paraview.simple import GetColorTransferFunction, GetOpacityTransferFunction, GetParaViewVersion

NAMES = [
    "Cool to Warm", "Viridis (matplotlib)", "Plasma (matplotlib)", "Inferno (matplotlib)", "Jet",
    "Rainbow Uniform", "Black-Body Radiation", "X Ray", "Blue Orange (divergent)", "Turbo",
]
# Where each preset's colours are compared: five points of its own x span, as fractions.
FRACTIONS = [0.0, 0.23, 0.5, 0.77, 1.0]


def file_name(name):
    return "".join(c if c.isalnum() else "_" for c in name).strip("_") + ".json"


def main(out_dir, samples_path):
    os.makedirs(out_dir, exist_ok=True)
    version = str(GetParaViewVersion())
    index, samples = [], []
    for i, name in enumerate(NAMES):
        lut = GetColorTransferFunction("pbvr_preset_%d" % i)
        if not lut.ApplyPreset(name, True):
            raise SystemExit("ParaView has no preset named '%s'" % name)
        rgb = [float(v) for v in lut.RGBPoints]
        space = str(lut.GetPropertyValue("ColorSpace")).strip("'")
        nan = [float(v) for v in lut.NanColor]
        preset = {"Name": name, "ColorSpace": space, "NanColor": nan, "RGBPoints": rgb,
                  "Creator": "ParaView %s (lut.ApplyPreset)" % version}
        with open(os.path.join(out_dir, file_name(name)), "w") as f:
            json.dump([preset], f, indent=1)
            f.write("\n")
        index.append({"name": name, "file": file_name(name)})
        # Sample ParaView's own evaluation of the same function (vtkColorTransferFunction::GetColor),
        # continuous (ParaView's default discretizes into 256 table entries).
        lut.Discretize = 0
        lut.UpdateVTKObjects()
        x0, x1 = rgb[0], rgb[-4]
        vtk_lut = lut.GetClientSideObject()
        points = []
        for t in FRACTIONS:
            x = x0 + t * (x1 - x0)
            c = [0.0, 0.0, 0.0]
            vtk_lut.GetColor(x, c)
            points.append({"x": x, "rgb": [float(v) for v in c]})
        samples.append({"name": name, "ColorSpace": space, "samples": points})
    with open(os.path.join(out_dir, "index.json"), "w") as f:
        json.dump({"paraview": version, "presets": index}, f, indent=1)
        f.write("\n")
    with open(samples_path, "w") as f:
        json.dump({"paraview": version, "presets": samples}, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit("usage: pvbatch extract-paraview-presets.py OUT_PRESET_DIR OUT_SAMPLES_JSON")
    main(sys.argv[1], sys.argv[2])
