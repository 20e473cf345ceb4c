find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED)

# Debian's TetGen 1.5 ships a header and libtet, no CMake config.
find_path(TETGEN_INCLUDE_DIR tetgen.h REQUIRED)
find_library(TETGEN_LIBRARY tet REQUIRED)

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
    target_include_directories(tetdeform PUBLIC ${CHOLMOD_INCLUDE_DIR})
    target_link_libraries(tetdeform PUBLIC ${CHOLMOD_LIBRARY})
    target_compile_definitions(tetdeform PUBLIC TETDEFORM_HAVE_CHOLMOD)
    message(STATUS "tetdeform: sparse Cholesky = CHOLMOD (${CHOLMOD_LIBRARY})")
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
