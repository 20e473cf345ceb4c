# Compiles through ccache when it is installed (scripts/setup.sh installs it): the five builds of
# the test command (Release, the extra Python modules, ASan, fuzzing) then cost seconds when
# nothing changed, in any clone (paths are hashed relative to the source folder), instead of
# half of a run's time. Included by the top project and by tests/fuzz.
find_program(TETDEFORM_CCACHE ccache)
if(TETDEFORM_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  get_filename_component(tetdeform_source_root ${CMAKE_CURRENT_LIST_DIR}/.. ABSOLUTE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${tetdeform_source_root}
      CCACHE_NOHASHDIR=1 ${TETDEFORM_CCACHE})
endif()
