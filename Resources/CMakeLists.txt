install(DIRECTORY Electrodes Presets Cases Conductivity
  DESTINATION "${CMAKE_INSTALL_DATADIR}/dbsplan/Resources"
  COMPONENT resources)
