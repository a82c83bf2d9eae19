install(DIRECTORY Electrodes Presets Cases
  DESTINATION "${CMAKE_INSTALL_DATADIR}/dbsplan/Resources"
  COMPONENT resources)
