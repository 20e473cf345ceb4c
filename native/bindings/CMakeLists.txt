# The Python module tetdeform._native, built for the interpreter given as -DPython_EXECUTABLE
# (Blender's own Python: /usr/bin/python3.11 for Debian's Blender 3.4) and written straight into
# the add-on package so that addon/tetdeform is importable and installable as it stands.
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3.7 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)

pybind11_add_module(_native module.cpp bind_mesh.cpp bind_solver.cpp bind_meshing.cpp
                    bind_applications.cpp bind_transfer.cpp bind_meshik.cpp)
target_link_libraries(_native PRIVATE tetdeform)
target_compile_options(_native PRIVATE -Wall -Wextra)
# scripts/package.sh bundles the shared libraries the module needs in tetdeform/lib/. DT_RPATH
# (not RUNPATH) because the loader applies it to the libraries those libraries need as well
# (CHOLMOD's AMD, METIS, BLAS...); where lib/ does not exist, as in a checkout, the system's
# are used.
target_link_options(_native PRIVATE "LINKER:--disable-new-dtags")
set_target_properties(_native PROPERTIES BUILD_RPATH "\$ORIGIN/lib")
# A second build (the sanitizer one, scripts/test-sanitizers.sh) puts its module elsewhere.
set(TETDEFORM_MODULE_DIR ${CMAKE_SOURCE_DIR}/addon/tetdeform CACHE PATH
    "Folder the Python module _native is written to")
set_target_properties(_native PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${TETDEFORM_MODULE_DIR}
  # Single-config generators put the module there directly; multi-config ones get the same
  # folder for every configuration instead of a Release/ subfolder.
  LIBRARY_OUTPUT_DIRECTORY_RELEASE ${TETDEFORM_MODULE_DIR}
  LIBRARY_OUTPUT_DIRECTORY_DEBUG ${TETDEFORM_MODULE_DIR}
  LIBRARY_OUTPUT_DIRECTORY_RELWITHDEBINFO ${TETDEFORM_MODULE_DIR})
message(STATUS "tetdeform: Python module for ${Python_EXECUTABLE} (${Python_VERSION})")
