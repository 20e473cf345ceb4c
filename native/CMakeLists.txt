# Eigen 3.3 or later, 5 (Debian unstable) included. No version is asked of find_package: each
# Eigen's version file accepts only requests of its own major version (3.4's refuses even the
# range 3.3...5), so the version is checked here.
find_package(Eigen3 REQUIRED NO_MODULE)
if(Eigen3_VERSION VERSION_LESS 3.3)
  message(FATAL_ERROR "tetdeform needs Eigen 3.3 or later; found ${Eigen3_VERSION}")
endif()
find_package(OpenMP REQUIRED)

# Debian's TetGen 1.5 ships a header and libtet, no CMake config. One TetGen for every build:
# 1.6 replaced the internal steps src/meshing/tetrahedralize.cpp drives and meshes the same
# input differently (docs/meshing.md, "One TetGen"), so the add-on would not behave the same
# on every platform. Where the distribution has only 1.6 (Debian 13 and later), Debian 12's
# libtet1.5-dev installs as it is.
find_path(TETGEN_INCLUDE_DIR tetgen.h REQUIRED)
find_library(TETGEN_LIBRARY tet REQUIRED)
file(STRINGS ${TETGEN_INCLUDE_DIR}/tetgen.h TETGEN_VERSION_LINE REGEX "^// +Version [0-9.]+" LIMIT_COUNT 1)
string(REGEX MATCH "[0-9]+\\.[0-9]+" TETGEN_VERSION "${TETGEN_VERSION_LINE}")
if(NOT TETGEN_VERSION VERSION_EQUAL 1.5)
  message(FATAL_ERROR "tetdeform needs TetGen 1.5 (Debian: libtet1.5-dev); "
                      "${TETGEN_INCLUDE_DIR}/tetgen.h is version '${TETGEN_VERSION}'. "
                      "See docs/meshing.md, \"One TetGen\".")
endif()

file(GLOB_RECURSE TETDEFORM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tetdeform STATIC ${TETDEFORM_SOURCES})
target_include_directories(tetdeform PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                     PRIVATE ${TETGEN_INCLUDE_DIR})
target_link_libraries(tetdeform PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX PRIVATE ${TETGEN_LIBRARY})
target_compile_options(tetdeform PRIVATE -Wall -Wextra)
# Eigen's own threading would fight OpenMP loops over tets for the two cores.
target_compile_definitions(tetdeform PUBLIC EIGEN_DONT_PARALLELIZE)

if(TETDEFORM_USE_CHOLMOD)
  find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
  find_library(CHOLMOD_LIBRARY cholmod)
  if(CHOLMOD_INCLUDE_DIR AND CHOLMOD_LIBRARY)
    # Not linked: src/cholmod_library.cpp opens this very library (its soname, from the file
    # the development link points to) at run time, apart from any CHOLMOD of the host process.
    get_filename_component(cholmod_file ${CHOLMOD_LIBRARY} REALPATH)
    get_filename_component(cholmod_file ${cholmod_file} NAME)
    string(REGEX MATCH "^libcholmod\\.so\\.[0-9]+" TETDEFORM_CHOLMOD_SONAME ${cholmod_file})
    target_include_directories(tetdeform PUBLIC ${CHOLMOD_INCLUDE_DIR})
    target_link_libraries(tetdeform PUBLIC ${CMAKE_DL_LIBS})
    target_compile_definitions(tetdeform PUBLIC TETDEFORM_HAVE_CHOLMOD
                               PRIVATE TETDEFORM_CHOLMOD_SONAME="${TETDEFORM_CHOLMOD_SONAME}")
    message(STATUS "tetdeform: sparse Cholesky = CHOLMOD (${TETDEFORM_CHOLMOD_SONAME}, opened at run time)")
  else()
    message(WARNING "tetdeform: CHOLMOD not found, falling back to Eigen SimplicialLDLT")
  endif()
endif()

if(TETDEFORM_BUILD_BENCH)
  # One executable per bench/bench_<topic>.cpp, all writing bench/results/<name>.jsonl.
  file(GLOB TETDEFORM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_*.cpp)
  foreach(src ${TETDEFORM_BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(tetdeform_${name} ${src})
    target_link_libraries(tetdeform_${name} PRIVATE tetdeform)
  endforeach()
endif()

if(TETDEFORM_BUILD_PYTHON AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bindings/CMakeLists.txt)
  add_subdirectory(bindings)
  # The mesher lives next to the module (TETDEFORM_MODULE_DIR is defined by bindings/).
  add_subdirectory(tools)
endif()
