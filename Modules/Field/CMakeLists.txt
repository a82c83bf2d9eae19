set(classes
  vtkDBSFieldResampler
  vtkDBSFieldSolver
  vtkDBSParametricFieldSource)

# The linear-solver interface and its Eigen back end stay private: no Eigen
# type appears in a wrapped header. dbsTetraBasis.h (private, header-only):
# the barycentric coordinates and P1 / P2 basis that the solver and the
# resampler share.
vtk_module_add_module(DBS::Field
  CLASSES ${classes}
  SOURCES dbsFieldLinearSolver.cxx
  PRIVATE_HEADERS dbsFieldLinearSolver.h dbsTetraBasis.h)

vtk_module_link(DBS::Field PRIVATE Eigen3::Eigen)
