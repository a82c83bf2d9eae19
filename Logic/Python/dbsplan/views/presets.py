# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Volume presets (``Resources/Presets/volume.json``: colour and opacity as
functions of a percentile window of the image) and the colours of leads."""
import numpy as np
from vtkmodules.vtkCommonDataModel import vtkImageData, vtkPiecewiseFunction
from vtkmodules.vtkRenderingCore import vtkColorTransferFunction, vtkVolumeProperty

from .. import imageio
from ..errors import RenderError
from ..resources import load_json, resource

#: CT bone threshold (HU) of the registration picture and the fused skull.
BONE_HU = 300.0
# Contact colours by state (RGB); insulation is the lead body.
STATE_COLOURS = {"cathode": (1.0, 0.55, 0.1), "anode": (0.2, 0.5, 1.0), "off": (0.78, 0.78, 0.8)}
INSULATION_COLOUR = (0.32, 0.33, 0.38)


def preset(name: str) -> dict:
    presets = load_json(resource("Presets", "volume.json"))
    if name not in presets:
        raise RenderError(f"unknown volume preset '{name}'; known: {', '.join(sorted(presets))}")
    return presets[name]


def intensity_window(image: vtkImageData, low_percentile: float, high_percentile: float):
    values = imageio.scalars(image)
    low, high = np.percentile(values, [low_percentile, high_percentile])
    if not high > low:
        high = low + 1.0  # constant image: any window shows it
    return float(low), float(high)


def volume_property(image: vtkImageData, preset_name: str) -> vtkVolumeProperty:
    p = preset(preset_name)
    low, high = intensity_window(image, p["low_percentile"], p["high_percentile"])
    colour = vtkColorTransferFunction()
    for t, r, g, b in p["color"]:
        colour.AddRGBPoint(low + t * (high - low), r, g, b)
    opacity = vtkPiecewiseFunction()
    for t, a in p["opacity"]:
        opacity.AddPoint(low + t * (high - low), a)
    prop = vtkVolumeProperty()
    prop.SetColor(colour)
    prop.SetScalarOpacity(opacity)
    prop.SetScalarOpacityUnitDistance(p.get("unit_distance_mm", 2.0))
    prop.SetInterpolationTypeToLinear()
    if p.get("shade", True):
        prop.ShadeOn()
        prop.SetAmbient(p.get("ambient", 0.3))
        prop.SetDiffuse(p.get("diffuse", 0.7))
        prop.SetSpecular(p.get("specular", 0.1))
    return prop
