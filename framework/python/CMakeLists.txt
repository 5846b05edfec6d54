# The Python module `flexloc` (pybind11, Debian pybind11-dev), built with the project when
# pybind11 and the Python headers are found. It lands in build/lib/python3/dist-packages and is
# installed to <prefix>/${FLEXLOC_PYTHON_INSTALL_DIR}: two levels below lib/, so it finds the
# plugins in lib/flexloc/plugins and libflexloc_core in lib/ relative to itself.

# Debian's interpreter, whose numpy/scipy/pytest packages the module and its tests use (a
# pyenv or venv python3 earlier in PATH would otherwise be chosen). -DPython_EXECUTABLE=... wins.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python COMPONENTS Interpreter Development.Module)
if(NOT Python_FOUND)
  message(STATUS "flexloc: Python headers not found, no Python module")
  return()
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG)
if(NOT pybind11_FOUND)
  message(STATUS "flexloc: pybind11 (pybind11-dev) not found, no Python module")
  return()
endif()
message(STATUS "flexloc: Python module for ${Python_EXECUTABLE} (${Python_VERSION})")

set(FLEXLOC_PYTHON_INSTALL_DIR "lib/python3/dist-packages" CACHE STRING
    "where `cmake --install` puts the Python module, relative to the prefix (keep it two levels below lib/)")
set(FLEXLOC_PYTHON_OUTPUT_DIR ${CMAKE_BINARY_DIR}/lib/python3/dist-packages)

# NO_EXTRAS: no LTO (its serial LTRANS step printed a linker warning; the time is spent in the engine, which is not LTO-built either).
pybind11_add_module(flexloc_python MODULE NO_EXTRAS flexloc_module.cpp)
target_link_libraries(flexloc_python PRIVATE flexloc_engine)
set_target_properties(flexloc_python PROPERTIES
  OUTPUT_NAME flexloc
  LIBRARY_OUTPUT_DIRECTORY ${FLEXLOC_PYTHON_OUTPUT_DIR}
  BUILD_RPATH "$ORIGIN/../.."
  INSTALL_RPATH "$ORIGIN/../..")
add_dependencies(flexloc_python flexloc_plugins)
flexloc_warnings(flexloc_python)
install(TARGETS flexloc_python LIBRARY DESTINATION ${FLEXLOC_PYTHON_INSTALL_DIR})

# pytest under CTest (python3-pytest, python3-scipy): the module, and the CLI's exports.
if(FLEXLOC_BUILD_TESTS)
  add_test(NAME python_flexloc
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests
           WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(python_flexloc PROPERTIES LABELS "python;e2e"
    ENVIRONMENT "PYTHONPATH=${FLEXLOC_PYTHON_OUTPUT_DIR};FLEXLOC_CLI=$<TARGET_FILE:flexloc>;PYTHONDONTWRITEBYTECODE=1")
endif()
