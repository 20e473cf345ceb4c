# tetdeform_mesher runs TetGen in a child process of the add-on (see tetdeform_mesher.cpp). It is
# written next to the Python module and finds the bundled libraries the same way: through an
# $ORIGIN/lib DT_RPATH (native/bindings/CMakeLists.txt says why RPATH and not RUNPATH).
add_executable(tetdeform_mesher tetdeform_mesher.cpp)
target_link_libraries(tetdeform_mesher PRIVATE tetdeform)
target_compile_options(tetdeform_mesher PRIVATE -Wall -Wextra)
target_link_options(tetdeform_mesher PRIVATE "LINKER:--disable-new-dtags")
set_target_properties(tetdeform_mesher PROPERTIES
  BUILD_RPATH "\$ORIGIN/lib"
  RUNTIME_OUTPUT_DIRECTORY ${TETDEFORM_MODULE_DIR}
  RUNTIME_OUTPUT_DIRECTORY_RELEASE ${TETDEFORM_MODULE_DIR}
  RUNTIME_OUTPUT_DIRECTORY_DEBUG ${TETDEFORM_MODULE_DIR}
  RUNTIME_OUTPUT_DIRECTORY_RELWITHDEBINFO ${TETDEFORM_MODULE_DIR})
