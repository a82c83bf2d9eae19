set(classes
  vtkDBSHeadPhantomSource
  vtkDBSLeadVoxelizer)

vtk_module_add_module(DBS::Filters
  CLASSES ${classes})

# GLM is header-only; its vector types keep the geometry close to the GLSL
# that the renderer uses for the same computations.
vtk_module_link(DBS::Filters PRIVATE glm::glm)
