# The DDS layer: conversion and validation, in-process publish/subscribe on
# loopback, two processes (this test and net_peer) exchanging observations,
# and DDS Security among five net_peer processes.
corral_add_test(net observations)
corral_add_test(net pubsub)
corral_add_test(net status)
corral_add_test(net world_truth)
corral_add_test(net estimate)
add_executable(net_peer net_peer.cc)
target_link_libraries(net_peer PRIVATE corral::net GTest::gtest)
target_include_directories(net_peer PRIVATE ${CMAKE_SOURCE_DIR}/tests)
corral_add_test(net multiprocess)
target_compile_definitions(multiprocess_test PRIVATE CORRAL_NET_PEER="$<TARGET_FILE:net_peer>")
add_dependencies(multiprocess_test net_peer)
corral_add_test(net security)
target_compile_definitions(security_test PRIVATE CORRAL_NET_PEER="$<TARGET_FILE:net_peer>")
add_dependencies(security_test net_peer)
