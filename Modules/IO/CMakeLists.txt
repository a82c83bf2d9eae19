set(classes
  vtkDBSDICOMSeriesReader
  vtkDBSImageReader
  vtkDBSImageWriter
  vtkDBSMeditReader
  vtkDBSMeditWriter)

# The NRRD parser is private; the atomic-write helper is public C++ (the
# quad view writes its PNG through it) but not wrapped.
set(private_classes
  dbsDICOMGeometry
  dbsNiftiHeader
  dbsNrrdFile
  dbsReaderErrors
  dbsResourceGuard)

vtk_module_add_module(DBS::IO
  CLASSES ${classes}
  SOURCES dbsAtomicFile.cxx
  NOWRAP_HEADERS dbsAtomicFile.h
  PRIVATE_CLASSES ${private_classes})

# vtkDICOM reads the DICOM series (vtkDBSDICOMSeriesReader). It is linked
# here rather than named in vtk.module: Debian ships no wrapping hierarchy
# file for it, and no public header of ours includes it.
vtk_module_link(DBS::IO PRIVATE VTK::DICOM)
