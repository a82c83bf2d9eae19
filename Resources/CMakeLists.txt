install(DIRECTORY Electrodes Presets Cases Conductivity
  DESTINATION "${CMAKE_INSTALL_DATADIR}/dbsplan/Resources"
  COMPONENT resources)
install(FILES "${CMAKE_SOURCE_DIR}/LICENSE" DESTINATION "${CMAKE_INSTALL_DATADIR}/doc/dbsplan" COMPONENT resources)
