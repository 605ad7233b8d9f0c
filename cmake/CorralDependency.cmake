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

# corral_add_test(<module> <name> [LIBS...] [LABELS...] [LOCK <resource>]):
# builds tests/<module>/<name>_test.cc into <name>_test, links GoogleTest and
# the module, and registers every test with CTest under the label <module>.
# Tests holding the same LOCK never run at the same time (the closed-loop
# multi-process runs: four processes each would starve on two cores).
function(corral_add_test module name)
  cmake_parse_arguments(ARG "" "LOCK" "LIBS;LABELS" ${ARGN})
  add_executable(${name}_test ${CMAKE_SOURCE_DIR}/tests/${module}/${name}_test.cc)
  target_link_libraries(${name}_test PRIVATE corral::${module} ${ARG_LIBS} GTest::gmock GTest::gtest_main)
  target_include_directories(${name}_test PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  gtest_discover_tests(${name}_test TEST_LIST ${name}_test_TESTS DISCOVERY_TIMEOUT 60)
  # The properties go in a CTest include file of our own, read after the
  # discovered tests: gtest_discover_tests' PROPERTIES flattens list values,
  # which split "module;slow" and dropped the RESOURCE_LOCK after it.
  set(labels ${module} ${ARG_LABELS})
  set(properties "LABELS \"${labels}\"")
  if(ARG_LOCK)
    string(APPEND properties " RESOURCE_LOCK ${ARG_LOCK}")
  endif()
  set(file "${CMAKE_CURRENT_BINARY_DIR}/${name}_test_properties.cmake")
  file(WRITE "${file}"
    "if(${name}_test_TESTS)\n"
    "  set_tests_properties(\${${name}_test_TESTS} PROPERTIES ${properties})\n"
    "endif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${file}")
endfunction()
