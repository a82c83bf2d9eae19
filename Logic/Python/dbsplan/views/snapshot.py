# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""snapshot.png: the MRI volume-rendered by VTK's vtkGPUVolumeRayCastMapper
(the fused pictures use DBS::Rendering's own vtkDBSMultiVolumeMapper, see
:mod:`dbsplan.views.fusion`), cut open through the focus, with the leads as
vtkDBSLeadActor (DBS::Rendering), each contact coloured by its state."""
from pathlib import Path
from typing import Sequence

from vtkmodules.vtkCommonDataModel import vtkImageData
from vtkmodules.vtkRenderingCore import vtkRenderWindow, vtkVolume
from vtkmodules.vtkRenderingVolume import vtkGPUVolumeRayCastMapper
import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: F401  (the GPU volume mapper)

from .. import imageio
from ..errors import RenderError
from .offscreen import capture, check_not_blank, write_png
from .presets import volume_property
from .scene import coronal_cut, volume_window


def volume_actor(image: vtkImageData, preset_name: str, clipping_planes=()) -> vtkVolume:
    # The mapper sees axis-aligned data; the direction goes into the prop's
    # matrix, so oblique acquisitions are placed correctly on any VTK.
    plain, placement = imageio.axis_aligned_copy(image)
    mapper = vtkGPUVolumeRayCastMapper()
    mapper.SetInputData(plain)
    mapper.SetBlendModeToComposite()
    mapper.AutoAdjustSampleDistancesOff()
    mapper.SetSampleDistance(0.5 * min(image.GetSpacing()))
    for plane in clipping_planes:
        mapper.AddClippingPlane(plane)
    volume = vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(volume_property(image, preset_name))
    volume.SetUserMatrix(placement)
    return volume


def scene(mri: vtkImageData, leads, focus, size: Sequence[int],
          preset_name: str = "t1-cutaway") -> vtkRenderWindow:
    """The MRI cut open by a coronal plane through `focus` (the posterior half
    stays), seen from anterior-right-superior, with all leads in front."""
    return volume_window(volume_actor(mri, preset_name, [coronal_cut(focus)]), leads, focus, size,
                         zoom=1.6)


def snapshot(mri: vtkImageData, leads, focus, size, path: Path) -> Path:
    window = scene(mri, leads, focus, size)
    mapper = window.GetRenderers().GetFirstRenderer().GetVolumes().GetLastProp().GetMapper()
    volume = window.GetRenderers().GetFirstRenderer().GetVolumes().GetLastProp()
    window.Render()
    if not mapper.IsRenderSupported(window, volume.GetProperty()):
        raise RenderError("this OpenGL context cannot run vtkGPUVolumeRayCastMapper")
    image = capture(window)
    check_not_blank(image, "snapshot")
    window.Finalize()
    return write_png(image, path)
