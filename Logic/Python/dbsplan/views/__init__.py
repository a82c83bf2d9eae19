# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Everything of the plan that draws, apart from the computing modules.

Modules, lowest first (each imports only those before it):

- :mod:`.offscreen`: the offscreen render window, reading its pixels, PNGs;
- :mod:`.presets`: volume presets (Resources/Presets) and intensity windows;
- :mod:`.leadviews`: lead actors, slice views with lead overlays, the quad view;
- :mod:`.scene`: the one 3D scene window (a volume and the leads, the
  camera from anterior-right-superior) that the snapshot and the fused
  pictures share;
- :mod:`.snapshot`: the volume-rendered MRI with its leads (snapshot.png);
- :mod:`.registration`: the MRI with the CT bone over it (registration_check.png);
- :mod:`.fusion`: brain, skull, fields and leads in one vtkDBSMultiVolumeMapper;
- :mod:`.meshpicture`: a tetrahedral mesh cut open (mesh.png).

Nothing here assumes X: the render window is VTK's default for the build
(GLX under Xvfb on Debian, OSMesa or EGL elsewhere), switched to offscreen
rendering.
"""
