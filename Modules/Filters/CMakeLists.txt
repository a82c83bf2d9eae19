set(classes
  vtkDBSHeadPhantomSource
  vtkDBSSkullStrip)

# Skull stripping's binary morphology (not a VTK class).
set(private_classes
  dbsBinaryMorphology)

vtk_module_add_module(DBS::Filters
  CLASSES ${classes}
  PRIVATE_CLASSES ${private_classes})

# GLM is header-only; its vector types keep the geometry close to the GLSL
# that the renderer uses for the same computations.
vtk_module_link(DBS::Filters PRIVATE glm::glm)

# OpenCV fills the holes of 2-D slices in vtkDBSSkullStrip.
vtk_module_link(DBS::Filters PRIVATE ${OpenCV_LIBS})
