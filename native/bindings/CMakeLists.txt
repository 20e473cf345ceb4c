# The Python module tetdeform._native, built for the interpreter given as -DPython_EXECUTABLE
# (Blender's own Python: /usr/bin/python3.11 for Debian's Blender 3.4) and written straight into
# the add-on package so that addon/tetdeform is importable and installable as it stands.
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3.7 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)

set(TETDEFORM_BINDING_SOURCES module.cpp bind_mesh.cpp bind_solver.cpp bind_meshing.cpp
    bind_applications.cpp bind_transfer.cpp bind_meshik.cpp)
pybind11_add_module(_native ${TETDEFORM_BINDING_SOURCES})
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

# The same module for other Pythons, from their headers alone: TETDEFORM_PYTHON_ROOTS lists the
# roots of systems (the test chroots, scripts/test-chroot.sh) with python3-dev and pybind11-dev
# installed. Only the bindings are compiled again; they link this build's core, so every module
# needs what this machine's build needs (its glibc, TetGen 1.5, SuiteSparse: the ones
# scripts/package.sh bundles), and one zip serves every Python (docs/addon.md). Each module is
# written to ${CMAKE_BINARY_DIR}/modules/ as _native<that Python's extension suffix>.
set(TETDEFORM_PYTHON_ROOTS "" CACHE STRING "Roots of systems whose Python headers to build the module for as well")
foreach(root ${TETDEFORM_PYTHON_ROOTS})
  file(GLOB headers LIST_DIRECTORIES true "${root}/usr/include/python3.*")
  list(FILTER headers INCLUDE REGEX "/python3\\.[0-9]+$")
  list(LENGTH headers count)
  if(NOT count EQUAL 1 OR NOT EXISTS "${root}/usr/include/pybind11/pybind11.h")
    message(FATAL_ERROR "tetdeform: ${root} needs exactly one python3-dev and pybind11-dev "
                        "(found: '${headers}')")
  endif()
  get_filename_component(version_dir ${headers} NAME)
  string(REGEX REPLACE "^python3\\.([0-9]+)$" "3\\1" tag ${version_dir})
  # Only the Python and pybind11 headers are copied out: the root's own C library headers must
  # not be seen, or the module would need that system's glibc.
  set(stage ${CMAKE_BINARY_DIR}/python-headers/cp${tag})
  file(REMOVE_RECURSE ${stage})
  file(COPY ${headers} ${root}/usr/include/pybind11 DESTINATION ${stage})
  # Debian keeps pyconfig.h per architecture, included as <x86_64-linux-gnu/python3.X/pyconfig.h>.
  file(GLOB arch_configs "${root}/usr/include/*-linux-gnu/${version_dir}")
  foreach(config ${arch_configs})
    get_filename_component(arch_dir ${config} DIRECTORY)
    get_filename_component(arch ${arch_dir} NAME)
    file(COPY ${config} DESTINATION ${stage}/${arch})
  endforeach()
  set(target _native_cp${tag})
  add_library(${target} MODULE ${TETDEFORM_BINDING_SOURCES})
  target_include_directories(${target} SYSTEM PRIVATE ${stage}/${version_dir} ${stage})
  target_link_libraries(${target} PRIVATE tetdeform)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
  target_link_options(${target} PRIVATE "LINKER:--disable-new-dtags")
  set_target_properties(${target} PROPERTIES
    PREFIX "" OUTPUT_NAME _native SUFFIX ".cpython-${tag}-${CMAKE_LIBRARY_ARCHITECTURE}.so"
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON BUILD_RPATH "\$ORIGIN/lib"
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/modules
    LIBRARY_OUTPUT_DIRECTORY_RELEASE ${CMAKE_BINARY_DIR}/modules
    LIBRARY_OUTPUT_DIRECTORY_RELWITHDEBINFO ${CMAKE_BINARY_DIR}/modules)
  message(STATUS "tetdeform: Python module for ${version_dir} of ${root}")
endforeach()
