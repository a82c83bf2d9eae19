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
  dbsReaderErrors)

vtk_module_add_module(DBS::IO
  CLASSES ${classes}
  SOURCES dbsAtomicFile.cxx
  NOWRAP_HEADERS dbsAtomicFile.h
  PRIVATE_CLASSES ${private_classes})

# vtkDICOM reads the DICOM series (vtkDBSDICOMSeriesReader). It is linked
# here rather than named in vtk.module: Debian ships no wrapping hierarchy
# file for it, and no public header of ours includes it.
vtk_module_link(DBS::IO PRIVATE VTK::DICOM)

# GDCM decodes vtkDICOM's compressed transfer syntaxes and prints its
# warnings to std::cerr; the reader catches them into one warning of its
# own (gdcm::Trace), so GDCM's common library is linked for that alone.
# (Debian's GDCMConfig.cmake names tools of another package: found by hand.)
find_path(DBS_GDCM_INCLUDE_DIR gdcmTrace.h PATH_SUFFIXES gdcm-3.0)
find_library(DBS_GDCM_COMMON_LIBRARY gdcmCommon)
if (DBS_GDCM_INCLUDE_DIR AND DBS_GDCM_COMMON_LIBRARY)
  vtk_module_include(DBS::IO PRIVATE "${DBS_GDCM_INCLUDE_DIR}")
  vtk_module_link(DBS::IO PRIVATE "${DBS_GDCM_COMMON_LIBRARY}")
  vtk_module_definitions(DBS::IO PRIVATE DBS_WITH_GDCM_TRACE)
endif ()
