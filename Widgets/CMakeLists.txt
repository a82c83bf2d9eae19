set(classes
  vtkDBSLeadRepresentation
  vtkDBSLeadToggleButtons
  vtkDBSLeadWidget
  vtkDBSQuadView
  vtkDBSTrajectoryView)

vtk_module_add_module(DBS::Widgets
  CLASSES ${classes}
  SOURCES dbsViewAnnotation.cxx
  PRIVATE_HEADERS dbsViewAnnotation.h)
