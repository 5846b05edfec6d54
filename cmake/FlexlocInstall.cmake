# `cmake --install build --prefix P`: the flexloc binary, the SDK (headers, libflexloc_core.so.N,
# the CMake package flexloc), the plugins in P/lib/flexloc/plugins (flexloc_add_plugin installs
# each) and the plot scripts in P/share/flexloc/plots, where the installed binary finds them.
include(CMakePackageConfigHelpers)

install(TARGETS flexloc RUNTIME DESTINATION ${FLEXLOC_INSTALL_BINDIR})
# flexloc_xerbla is what libflexloc_core.so needs at run time besides system libraries (SLICOT,
# LAPACK and gfortran are linked privately from their Debian packages).
install(TARGETS flexloc_core flexloc_xerbla EXPORT flexlocTargets
        LIBRARY DESTINATION ${FLEXLOC_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${FLEXLOC_INSTALL_INCLUDEDIR})
# The SDK headers: the plugin contract (include/flexloc/*.hpp), the plugin test helpers
# (include/flexloc/testing/) and the generated sdk_abi.hpp. Engine headers are not part of it.
install(DIRECTORY ${CMAKE_SOURCE_DIR}/framework/include/flexloc DESTINATION ${FLEXLOC_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.hpp" PATTERN "engine" EXCLUDE)
install(FILES ${CMAKE_BINARY_DIR}/generated/include/flexloc/sdk_abi.hpp
        DESTINATION ${FLEXLOC_INSTALL_INCLUDEDIR}/flexloc)
install(FILES ${CMAKE_SOURCE_DIR}/scripts/plots/flexloc_plot.py
        DESTINATION ${FLEXLOC_INSTALL_DATADIR}/plots)

install(EXPORT flexlocTargets NAMESPACE flexloc:: DESTINATION ${FLEXLOC_INSTALL_CMAKEDIR})
configure_package_config_file(${CMAKE_SOURCE_DIR}/cmake/flexlocConfig.cmake.in
  ${CMAKE_BINARY_DIR}/cmake/flexlocConfig.cmake
  INSTALL_DESTINATION ${FLEXLOC_INSTALL_CMAKEDIR}
  PATH_VARS FLEXLOC_INSTALL_INCLUDEDIR FLEXLOC_INSTALL_LIBDIR FLEXLOC_INSTALL_PLUGINDIR FLEXLOC_INSTALL_BINDIR)
# The package's version is the SDK's: a plugin project asks for find_package(flexloc 2).
write_basic_package_version_file(${CMAKE_BINARY_DIR}/cmake/flexlocConfigVersion.cmake
  VERSION ${FLEXLOC_SDK_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_BINARY_DIR}/cmake/flexlocConfig.cmake ${CMAKE_BINARY_DIR}/cmake/flexlocConfigVersion.cmake
              ${CMAKE_SOURCE_DIR}/cmake/FlexlocPlugin.cmake
        DESTINATION ${FLEXLOC_INSTALL_CMAKEDIR})
