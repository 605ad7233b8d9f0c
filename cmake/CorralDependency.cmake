# corral_require(<Package> <debian-package> [find_package args...]): find_package
# that fails configure with the Debian package a user has to install.
macro(corral_require package debian)
  find_package(${package} ${ARGN} QUIET)
  if(NOT ${package}_FOUND)
    message(FATAL_ERROR
      "Corral needs ${package}: install it with `sudo apt-get install ${debian}` "
      "(or run the first Quick start command of README.md).")
  endif()
endmacro()

# corral_add_test(<module> <name> [LIBS...]): builds tests/<module>/<name>_test.cc
# into <name>_test, links GoogleTest and the module, and registers every test
# with CTest under the label <module>.
function(corral_add_test module name)
  cmake_parse_arguments(ARG "" "" "LIBS;LABELS" ${ARGN})
  add_executable(${name}_test ${CMAKE_SOURCE_DIR}/tests/${module}/${name}_test.cc)
  target_link_libraries(${name}_test PRIVATE corral::${module} ${ARG_LIBS} GTest::gmock GTest::gtest_main)
  target_include_directories(${name}_test PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  gtest_discover_tests(${name}_test
    PROPERTIES LABELS "${module};${ARG_LABELS}"
    DISCOVERY_TIMEOUT 60)
endfunction()
