set(classes
  vtkDBSFieldResampler
  vtkDBSFieldSolver
  vtkDBSParametricFieldSource)

# The linear-solver interface and its Eigen back end stay private: no Eigen
# type appears in a wrapped header.
vtk_module_add_module(DBS::Field
  CLASSES ${classes}
  SOURCES dbsFieldLinearSolver.cxx
  PRIVATE_HEADERS dbsFieldLinearSolver.h)

vtk_module_link(DBS::Field PRIVATE Eigen3::Eigen)
