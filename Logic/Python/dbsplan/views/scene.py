# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The 3D scene of the plan's pictures: one volume and the leads in an
offscreen window, seen from anterior-right-superior towards the focus. The
snapshot (VTK's GPU ray caster) and the fused pictures
(vtkDBSMultiVolumeMapper) differ only in the volume and the zoom."""
from typing import Sequence

import numpy as np
from vtkmodules.vtkCommonDataModel import vtkPlane
from vtkmodules.vtkRenderingCore import vtkRenderer, vtkRenderWindow

from .leadviews import lead_actors
from .offscreen import offscreen_window

#: Background of the 3D scenes (RGB).
BACKGROUND = (0.08, 0.09, 0.12)
#: Direction from the focus to the camera: anterior-right-superior.
VIEW_DIRECTION = (0.45, 1.0, 0.5)


def coronal_cut(focus) -> vtkPlane:
    """The coronal plane through `focus` that keeps the posterior half of a
    volume (as a clipping plane), so the leads inside it show."""
    plane = vtkPlane()
    plane.SetOrigin(*focus)
    plane.SetNormal(0.0, -1.0, 0.0)
    return plane


def volume_window(volume, leads, focus, size: Sequence[int], zoom: float = 1.4) -> vtkRenderWindow:
    """An offscreen window showing `volume` and the leads' actors, seen from
    anterior-right-superior towards `focus`, zoomed by `zoom` after the
    camera is reset to the whole scene."""
    renderer = vtkRenderer()
    renderer.SetBackground(*BACKGROUND)
    renderer.AddVolume(volume)
    for lead in leads:
        for actor in lead_actors(lead):
            renderer.AddActor(actor)
    window = offscreen_window(size)
    window.AddRenderer(renderer)
    camera = renderer.GetActiveCamera()
    camera.SetFocalPoint(*focus)
    camera.SetPosition(*(np.asarray(focus) + np.array(VIEW_DIRECTION) * 400.0))
    camera.SetViewUp(0.0, 0.0, 1.0)
    renderer.ResetCamera()
    camera.SetFocalPoint(*focus)
    camera.Zoom(zoom)
    renderer.ResetCameraClippingRange()
    return window
