set(classes
  vtkDBSMeditReader
  vtkDBSMeditWriter
  vtkDBSTetraMesher)

# CGAL is header-only and slow to compile: all of it lives in one translation
# unit (dbsMesh3.cxx) behind a plain C++ interface, so that editing the VTK
# classes never recompiles CGAL.
vtk_module_add_module(DBS::Meshing
  CLASSES ${classes}
  SOURCES dbsMesh3.cxx
  PRIVATE_HEADERS dbsMesh3.h)

vtk_module_link(DBS::Meshing PRIVATE CGAL::CGAL glm::glm)
