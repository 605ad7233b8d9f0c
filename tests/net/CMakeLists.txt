# The DDS layer: conversion and validation, in-process publish/subscribe on
# loopback, two processes (this test and net_peer) exchanging observations,
# and DDS Security among five net_peer processes.
corral_add_test(net observations)
corral_add_test(net pubsub)
corral_add_test(net status)
corral_add_test(net world_truth)
corral_add_test(net estimate)
corral_add_test(net ros2 LIBS opencv_imgcodecs opencv_core)
add_executable(net_peer net_peer.cc)
target_link_libraries(net_peer PRIVATE corral::net GTest::gtest)
target_include_directories(net_peer PRIVATE ${CMAKE_SOURCE_DIR}/tests)
corral_add_test(net multiprocess)
target_compile_definitions(multiprocess_test PRIVATE CORRAL_NET_PEER="$<TARGET_FILE:net_peer>")
add_dependencies(multiprocess_test net_peer)
corral_add_test(net security)
target_compile_definitions(security_test PRIVATE CORRAL_NET_PEER="$<TARGET_FILE:net_peer>")
add_dependencies(security_test net_peer)
# Cyclone's bytes of every ROS 2 type against @foxglove/rosmsg2-serialization
# (the npm fixture of tests/datasets).
if(CORRAL_NPM AND CORRAL_NODE)
  add_executable(ros2_npm_test ros2_npm_test.cc)
  target_link_libraries(ros2_npm_test PRIVATE corral::net GTest::gtest_main GTest::gtest)
  target_include_directories(ros2_npm_test PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  target_compile_definitions(ros2_npm_test PRIVATE CORRAL_NPM_DIR="${CMAKE_BINARY_DIR}/tests/npm")
  add_test(NAME ros2_npm COMMAND ros2_npm_test)
  set_tests_properties(ros2_npm PROPERTIES FIXTURES_REQUIRED npm LABELS net)
endif()
# The endpoint bundles, a robot's share of the observations and the
# world/robot lockstep, in threads on one loopback domain.
corral_add_test(net robot_endpoints LIBS opencv_imgcodecs opencv_core)
corral_add_test(net observation_share)
corral_add_test(net lockstep)
