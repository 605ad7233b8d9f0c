corral_add_test(scene scene LIBS GTest::gmock)
target_compile_definitions(scene_test PRIVATE CORRAL_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
corral_add_test(scene team LIBS GTest::gmock)
