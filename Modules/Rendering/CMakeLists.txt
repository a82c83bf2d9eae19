set(classes
  vtkDBSLeadActor
  vtkDBSLeadSliceOverlay
  vtkDBSLeadSource)

vtk_module_add_module(DBS::Rendering
  CLASSES ${classes})

vtk_module_link(DBS::Rendering PRIVATE glm::glm)
