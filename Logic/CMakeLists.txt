set(classes
  vtkDBSImageReader
  vtkDBSImageWriter)

set(private_classes
  dbsNrrdFile)

vtk_module_add_module(DBS::Logic
  CLASSES ${classes}
  PRIVATE_CLASSES ${private_classes})
