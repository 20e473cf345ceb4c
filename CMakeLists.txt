cmake_minimum_required(VERSION 3.18)
project(tetdeform LANGUAGES CXX VERSION 0.1.0)
include(native/ccache.cmake)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)  # the core is linked into the Python module
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(TETDEFORM_USE_CHOLMOD "Use SuiteSparse CHOLMOD for sparse Cholesky (else Eigen SimplicialLDLT)" ON)
option(TETDEFORM_BUILD_TESTS "Build the GoogleTest suites" ON)
option(TETDEFORM_BUILD_BENCH "Build the benchmark executable" ON)
option(TETDEFORM_BUILD_PYTHON "Build the pybind11 module into addon/tetdeform" ON)

add_subdirectory(native)

if(TETDEFORM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
