set(classes
  vtkDBSImageReader
  vtkDBSImageWriter
  vtkDBSMeditReader
  vtkDBSMeditWriter)

# The NRRD parser is private; the atomic-write helper is public C++ (the
# quad view writes its PNG through it) but not wrapped.
set(private_classes
  dbsNiftiHeader
  dbsNrrdFile
  dbsReaderErrors)

vtk_module_add_module(DBS::IO
  CLASSES ${classes}
  SOURCES dbsAtomicFile.cxx
  NOWRAP_HEADERS dbsAtomicFile.h
  PRIVATE_CLASSES ${private_classes})
