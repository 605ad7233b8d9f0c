corral_add_test(datasets dataset LIBS opencv_imgcodecs)
corral_add_test(datasets frame_reader LIBS opencv_imgcodecs)
# libpng (which libopencv-dev brings) writes PNGs with each row filter forced.
corral_require(PNG libpng-dev)
corral_add_test(datasets png_rgb LIBS opencv_imgcodecs opencv_imgproc ZLIB::ZLIB PNG::PNG)
target_compile_definitions(png_rgb_test PRIVATE CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
corral_add_test(datasets mcap LIBS ZLIB::ZLIB)
corral_add_test(datasets ros2_messages)

# Independent MCAP and CDR implementations from the npm registry, pinned by
# tests/npm/package-lock.json: the fixture test npm_ci installs them into the
# build tree, so `ctest` sets up what mcap_npm_test needs.
find_program(CORRAL_NPM npm)
find_program(CORRAL_NODE node)
if(CORRAL_NPM AND CORRAL_NODE)
  set(npm_dir "${CMAKE_BINARY_DIR}/tests/npm")
  foreach(f package.json package-lock.json mcap_check.mjs mcap_write.mjs cdr_check.mjs)
    configure_file("${CMAKE_SOURCE_DIR}/tests/npm/${f}" "${npm_dir}/${f}" COPYONLY)
  endforeach()
  add_test(NAME npm_ci COMMAND "${CORRAL_NPM}" ci --ignore-scripts --no-audit --no-fund
           WORKING_DIRECTORY "${npm_dir}")
  set_tests_properties(npm_ci PROPERTIES FIXTURES_SETUP npm LABELS datasets)
  add_executable(mcap_npm_test mcap_npm_test.cc)
  target_link_libraries(mcap_npm_test PRIVATE corral::datasets opencv_imgcodecs GTest::gmock
                                              GTest::gtest_main)
  target_compile_definitions(mcap_npm_test PRIVATE CORRAL_NPM_DIR="${npm_dir}"
                                                   CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_test(NAME mcap_npm COMMAND mcap_npm_test)
  set_tests_properties(mcap_npm PROPERTIES FIXTURES_REQUIRED npm LABELS datasets)
else()
  message(STATUS "npm or node not found: the MCAP and CDR cross-checks (mcap_npm) are not built")
endif()
