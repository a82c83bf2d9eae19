set(classes
  vtkDBSAnalyticPotential
  vtkDBSVoxelTetraMesher)

vtk_module_add_module(DBS::TestingSupport
  CLASSES ${classes})
