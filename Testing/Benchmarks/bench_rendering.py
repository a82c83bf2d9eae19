"""Benchmark: vtkDBSMultiVolumeMapper against VTK 9.1's GPU ray caster, same
data, same transfer functions, same sample distance, same run, offscreen
under Xvfb / Mesa llvmpipe.

  1. Fused: ours with MRI (uint8) + CT (int16), 256^3 each, vs VTK's
     vtkGPUVolumeRayCastMapper with vtkMultiVolume (2 inputs), 512 x 512.
  2. Single: ours with the MRI only vs vtkGPUVolumeRayCastMapper, 512 x 512.
  3. Empty-space skipping: ours fused and MRI-only with and without it (the
     images must be identical; the largest difference is reported).
  4. Image error against frame time for several sample distances: ours
     (GPU) against the CPU reference at step 0.1 voxel, 128 x 128 pixels on
     a 128^3 copy of the data (the reference at 0.1 voxel on 256^3 at 512^2
     would take an hour on two cores).

Frame times are medians of repeated renders, each after a 2-degree camera
turn (so nothing is cached), after two warm-up frames; the two sides of each
comparison render in turn (interleaved), so load from other processes on the
shared machine hits both alike. matplotlib comes from
a venv this script makes (build/bench-venv). Writes
Documentation/Benchmarks/rendering.md and rendering.png and ends with the
headline lines `bench rendering <metric> <value>`.
"""
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("DBSPLAN_BUILD_DIR", ROOT / "build"))
VENV = BUILD / "bench-venv"
OUT = ROOT / "Documentation" / "Benchmarks"


def ensure_venv():
    if Path(sys.prefix).resolve() == VENV.resolve():
        return
    python = VENV / "bin" / "python"
    if not python.exists():
        subprocess.run(["/usr/bin/python3", "-m", "venv", "--system-site-packages", str(VENV)],
                       check=True)
    if subprocess.run([str(python), "-c", "import matplotlib"], capture_output=True).returncode:
        subprocess.run([str(python), "-m", "pip", "install", "-q", "matplotlib"], check=True)
    os.execv(str(python), [str(python), __file__, *sys.argv[1:]])


ensure_venv()

import matplotlib  # noqa: E402
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy  # noqa: E402
from vtkmodules.vtkCommonDataModel import vtkImageData, vtkPiecewiseFunction  # noqa: E402
from vtkmodules.vtkRenderingCore import (vtkColorTransferFunction, vtkRenderer,  # noqa: E402
                                         vtkRenderWindow, vtkVolume, vtkVolumeProperty,
                                         vtkWindowToImageFilter)
from vtkmodules.vtkRenderingVolume import vtkGPUVolumeRayCastMapper, vtkMultiVolume  # noqa: E402
import vtkmodules.vtkRenderingOpenGL2  # noqa: E402,F401
import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: E402,F401  (the GPU mapper implementation)

from dbsplan.vtkDBSRendering import (vtkDBSMultiVolumeMapper,  # noqa: E402
                                     vtkDBSMultiVolumeReferenceRenderer)

N = 256
SIZE = 512
FRAMES = 5


def volumes(n):
    """MRI (uint8): a textured ball, 0 outside (brain-masked); CT (int16, HU):
    air -1000, soft tissue 40 inside, a bone shell ~1200 around the ball."""
    c = (n - 1) / 2.0
    z, y, x = np.mgrid[0:n, 0:n, 0:n].astype(np.float32)
    x, y, z = (x - c) / n, (y - c) / n, (z - c) / n
    r = np.sqrt(x * x + y * y + z * z)
    mri = np.where(r < 0.36, 70 + 140 * (1 - r / 0.36) + 25 * np.sin(40 * x) * np.cos(30 * y), 0)
    ct = np.where(r < 0.4, 40, -1000) + np.where((r > 0.4) & (r < 0.46), 2240 + 300 * z, 0)
    return mri.astype(np.uint8), ct.astype(np.int16)


def image(values, spacing):
    out = vtkImageData()
    out.SetDimensions(values.shape[2], values.shape[1], values.shape[0])
    out.SetSpacing(spacing, spacing, spacing)
    c = -(values.shape[0] - 1) * spacing / 2
    out.SetOrigin(c, c, c)
    array = numpy_to_vtk(np.ascontiguousarray(values).ravel(), deep=True)
    array.SetName("scalars")  # one name for both: vtkMultiVolume needs it
    out.GetPointData().SetScalars(array)
    return out


def prop(low, high, c0, c1, a1):
    colour = vtkColorTransferFunction()
    colour.AddRGBPoint(low, *c0)
    colour.AddRGBPoint(high, *c1)
    opacity = vtkPiecewiseFunction()
    opacity.AddPoint(low, 0.0)
    opacity.AddPoint(high, a1)
    p = vtkVolumeProperty()
    p.SetColor(colour)
    p.SetScalarOpacity(opacity)
    p.SetScalarOpacityUnitDistance(1.0)
    p.SetInterpolationTypeToLinear()
    p.ShadeOff()
    return p


def mri_prop():
    return prop(1.0, 255.0, (0.6, 0.4, 0.3), (1.0, 0.95, 0.85), 0.08)


def ct_prop():
    return prop(300.0, 2500.0, (0.8, 0.8, 0.6), (1.0, 1.0, 1.0), 0.3)


def window_for(volume, size):
    renderer = vtkRenderer()
    renderer.SetBackground(0, 0, 0)
    renderer.AddVolume(volume)
    window = vtkRenderWindow()
    window.SetOffScreenRendering(1)
    window.SetMultiSamples(0)
    window.SetSize(size, size)
    window.AddRenderer(renderer)
    camera = renderer.GetActiveCamera()
    camera.SetPosition(300, -500, 250)
    camera.SetFocalPoint(0, 0, 0)
    camera.SetViewUp(0, 0, 1)
    renderer.ResetCamera()
    return window, renderer


def frame_time(window, renderer):
    camera = renderer.GetActiveCamera()
    for _ in range(2):
        window.Render()
    times = []
    for _ in range(FRAMES):
        camera.Azimuth(2.0)
        start = time.perf_counter()
        window.Render()
        # Rendering is asynchronous: glFinish waits for the frame.
        window.WaitForCompletion()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def interleaved(windows, frames=2 * FRAMES - 1):
    """Median frame time of each (window, renderer), their frames taken in
    turn (a, b, a, b, ...) so a change of machine load hits all alike."""
    for window, _ in windows:
        window.Render()
        window.Render()
    times = [[] for _ in windows]
    for _ in range(frames):
        for i, (window, renderer) in enumerate(windows):
            renderer.GetActiveCamera().Azimuth(2.0)
            start = time.perf_counter()
            window.Render()
            window.WaitForCompletion()
            times[i].append(time.perf_counter() - start)
    return [statistics.median(t) for t in times]


def ours(mri, ct, step, size=SIZE, skipping=None):
    mapper = vtkDBSMultiVolumeMapper()
    if skipping is not None:
        mapper.SetEmptySpaceSkipping(skipping)
    mapper.SetMRIInputData(mri)
    mapper.SetInputProperty(0, mri_prop())
    if ct is not None:
        mapper.SetCTInputData(ct)
        mapper.SetInputProperty(1, ct_prop())
        mapper.SetBoneThreshold(300.0)
    mapper.SetSampleDistance(step)
    volume = vtkVolume()
    volume.SetMapper(mapper)
    window, renderer = window_for(volume, size)
    return window, renderer, mapper, volume


def vtk_single(mri, step):
    mapper = vtkGPUVolumeRayCastMapper()
    mapper.SetInputData(mri)
    mapper.AutoAdjustSampleDistancesOff()
    mapper.SetSampleDistance(step)
    volume = vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(mri_prop())
    return window_for(volume, SIZE)


def vtk_multi(mri, ct, step):
    mapper = vtkGPUVolumeRayCastMapper()
    mapper.SetInputData(mri)   # port 0
    mapper.SetInputDataObject(1, ct)
    mapper.AutoAdjustSampleDistancesOff()
    mapper.SetSampleDistance(step)
    multi = vtkMultiVolume()
    multi.SetMapper(mapper)
    keep = []
    for port, (p, _) in enumerate(((mri_prop(), mri), (ct_prop(), ct))):
        v = vtkVolume()
        v.SetProperty(p)
        multi.SetVolume(v, port)
        keep.append(v)
    window, renderer = window_for(multi, SIZE)
    window._keep = keep  # the member volumes must outlive the render
    return window, renderer


def rgb(window, size):
    grab = vtkWindowToImageFilter()
    grab.SetInput(window)
    grab.SetInputBufferTypeToRGB()
    grab.ReadFrontBufferOff()
    grab.Update()
    return vtk_to_numpy(grab.GetOutput().GetPointData().GetScalars()).reshape(size, size, 3) \
        .astype(np.float64)


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    mri_np, ct_np = volumes(N)
    mri, ct = image(mri_np, 1.0), image(ct_np, 1.0)
    step = 1.0
    rows = []
    # Ours and VTK's frames interleaved (see interleaved()).
    pair = [ours(mri, ct, step)[:2], vtk_multi(mri, ct, step)]
    fused_ours, fused_vtk = interleaved(pair)
    for w, _ in pair:
        w.Finalize()
    pair = [ours(mri, None, step)[:2], vtk_single(mri, step)]
    single_ours, single_vtk = interleaved(pair)
    for w, _ in pair:
        w.Finalize()
    rows.append(("fused MRI + CT", fused_ours, fused_vtk))
    rows.append(("MRI only", single_ours, single_vtk))

    # Empty-space skipping off and on, same run, frames interleaved (off, on,
    # off, on, ...) so a change of machine load hits both alike; the images
    # compared.
    skip_rows = []
    for name, ct_input in (("fused MRI + CT", ct), ("MRI only", None)):
        pairs = [ours(mri, ct_input, step, skipping=skipping)[:2] for skipping in (False, True)]
        without, with_skipping = interleaved(pairs)
        images = [rgb(w, SIZE) for w, _ in pairs]
        for w, _ in pairs:
            w.Finalize()
        skip_rows.append((name, without, with_skipping, float(np.abs(images[0] - images[1]).max())))

    # Error against frame time: 128^3 copy, 128 x 128 pixels, reference at 0.1 voxel.
    small_mri, small_ct = image(mri_np[::2, ::2, ::2].copy(), 2.0), image(ct_np[::2, ::2, ::2].copy(), 2.0)
    window, renderer, mapper, volume = ours(small_mri, small_ct, 0.2, size=128)
    window.Render()
    reference = vtkDBSMultiVolumeReferenceRenderer()
    reference.SetSampleDistance(0.2)  # 0.1 voxel of 2 mm
    start = time.perf_counter()
    ref = vtk_to_numpy(reference.Render(mapper, renderer, volume, 128, 128)
                       .GetPointData().GetScalars()).reshape(128, 128, 4)[:, :, :3] * 255.0
    reference_time = time.perf_counter() - start
    study = []
    for voxels in (4.0, 2.0, 1.0, 0.5, 0.25):
        mapper.SetSampleDistance(2.0 * voxels)
        window.Render()
        rmse = float(np.sqrt(((rgb(window, 128) - ref) ** 2).mean()))
        # Frame time at the benchmark size for the same step in voxels.
        w, r, *_ = ours(mri, ct, voxels)
        t = frame_time(w, r)
        w.Finalize()
        study.append((voxels, rmse, t))
    window.Finalize()

    lines = ["# Rendering benchmark", "",
             f"Two {N}^3 volumes (MRI uint8, CT int16 in HU), {SIZE} x {SIZE} pixels, the same "
             "transfer functions and sample distance (1 voxel) for both mappers, offscreen under "
             "Xvfb with Mesa llvmpipe on this machine (2 cores). Median of "
             f"{2 * FRAMES - 1} frames each, each after a 2-degree camera turn, ours and VTK's "
             "frames interleaved so that load from other processes hits both alike.", "",
             "| scene | ours (s/frame) | VTK (s/frame) | ours / VTK |", "|---|---|---|---|"]
    for name, a, b in rows:
        lines.append(f"| {name} | {a:.3f} | {b:.3f} | {a / b:.2f} |")
    lines += ["", "VTK: vtkGPUVolumeRayCastMapper with vtkMultiVolume (2 inputs) for the fused "
              "scene, the same mapper with one vtkVolume for the MRI only. Ours: "
              "vtkDBSMultiVolumeMapper (fused rule: MRI inside the brain, CT bone elsewhere).", "",
              "## Empty-space skipping", "",
              "Ours without and with empty-space skipping (`EmptySpaceSkipping`, on by default "
              "and so in the table above; occupancy grid of 8-voxel blocks, rebuilt on the CPU "
              "only when data, tables or geometry change), same data and camera path, "
              f"frames of the two interleaved, median of {2 * FRAMES - 1} each; the largest "
              "per-channel difference of the two final images in 8-bit levels.", "",
              "| scene | without (s/frame) | with (s/frame) | speed-up | image difference (levels) |",
              "|---|---|---|---|---|"]
    for name, a, b, d in skip_rows:
        lines.append(f"| {name} | {a:.3f} | {b:.3f} | {a / b:.2f} | {d:.0f} |")
    lines += ["",
              "## Image error against frame time", "",
              "RMSE (8-bit levels) of our GPU image against the CPU reference "
              "(vtkDBSMultiVolumeReferenceRenderer) at step 0.1 voxel, on a 128^3 copy at "
              f"128 x 128 pixels (reference: {reference_time:.1f} s); frame time of the same "
              f"step in voxels on the {N}^3 data at {SIZE}^2.", "",
              "| step (voxels) | RMSE (levels) | frame time (s) |", "|---|---|---|"]
    for voxels, rmse, t in study:
        lines.append(f"| {voxels} | {rmse:.2f} | {t:.3f} |")
    (OUT / "rendering.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot([s[2] for s in study], [s[1] for s in study], "o-")
    for voxels, rmse, t in study:
        ax.annotate(f"{voxels} vx", (t, rmse), textcoords="offset points", xytext=(4, 4))
    ax.set_xlabel(f"frame time at {SIZE}^2, {N}^3 (s)")
    ax.set_ylabel("RMSE vs 0.1-voxel reference (levels)")
    ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(OUT / "rendering.png", dpi=110)
    print("\n".join(lines))
    print(f"bench rendering fused_skipping_speedup {skip_rows[0][1] / skip_rows[0][2]:.3f}")
    print(f"bench rendering single_skipping_speedup {skip_rows[1][1] / skip_rows[1][2]:.3f}")
    print(f"bench rendering fused_time_ratio_vs_vtk_multivolume {fused_ours / fused_vtk:.3f}")
    print(f"bench rendering single_time_ratio_vs_vtk {single_ours / single_vtk:.3f}")


if __name__ == "__main__":
    main()
