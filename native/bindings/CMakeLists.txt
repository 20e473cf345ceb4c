# The Python module tetdeform._native, built for the interpreter given as -DPython_EXECUTABLE
# (Blender's own Python: /usr/bin/python3.11 for Debian's Blender 3.4) and written straight into
# the add-on package so that addon/tetdeform is importable and installable as it stands.
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3.7 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)

pybind11_add_module(_native module.cpp bind_mesh.cpp bind_solver.cpp bind_meshing.cpp
                    bind_applications.cpp)
target_link_libraries(_native PRIVATE tetdeform)
target_compile_options(_native PRIVATE -Wall -Wextra)
set_target_properties(_native PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_SOURCE_DIR}/addon/tetdeform
  # Single-config generators put the module there directly; multi-config ones get the same
  # folder for every configuration instead of a Release/ subfolder.
  LIBRARY_OUTPUT_DIRECTORY_RELEASE ${CMAKE_SOURCE_DIR}/addon/tetdeform
  LIBRARY_OUTPUT_DIRECTORY_DEBUG ${CMAKE_SOURCE_DIR}/addon/tetdeform
  LIBRARY_OUTPUT_DIRECTORY_RELWITHDEBINFO ${CMAKE_SOURCE_DIR}/addon/tetdeform)
message(STATUS "tetdeform: Python module for ${Python_EXECUTABLE} (${Python_VERSION})")
