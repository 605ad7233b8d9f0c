corral_add_test(apps cli LIBS GTest::gmock)
target_compile_definitions(cli_test PRIVATE
  CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CORRAL_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/scene/data")
corral_add_test(apps dataset_cli LIBS corral::datasets)
corral_add_test(apps render_cli LIBS corral::datasets)
target_compile_definitions(render_cli_test PRIVATE CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
corral_add_test(apps sample LIBS corral::datasets corral::scene LABELS slow)
target_compile_definitions(sample_test PRIVATE CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
corral_add_test(apps detect_cli LIBS GTest::gmock yaml-cpp opencv_imgcodecs)
target_compile_definitions(detect_cli_test PRIVATE CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
corral_add_test(apps replay_cli LIBS GTest::gmock yaml-cpp corral::datasets LABELS slow)
target_compile_definitions(replay_cli_test PRIVATE CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
corral_add_test(apps node LIBS GTest::gmock yaml-cpp corral::net opencv_imgcodecs LABELS slow
                LOCK team_processes)
target_compile_definitions(node_test PRIVATE
  CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}" CORRAL_BINARY="$<TARGET_FILE:corral>"
  CORRAL_NET_PEER="$<TARGET_FILE:net_peer>")
add_dependencies(node_test corral net_peer)
corral_add_test(apps world_cli LIBS GTest::gmock yaml-cpp corral::net LABELS slow LOCK team_processes)
target_compile_definitions(world_cli_test PRIVATE
  CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}" CORRAL_BINARY="$<TARGET_FILE:corral>")
add_dependencies(world_cli_test corral)
corral_add_test(apps keys_cli LIBS corral::net OpenSSL::Crypto)
target_compile_definitions(keys_cli_test PRIVATE CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
corral_add_test(apps equivalence LIBS GTest::gmock yaml-cpp corral::net corral::pipeline LABELS slow
                LOCK team_processes)
target_compile_definitions(equivalence_test PRIVATE
  CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}" CORRAL_BINARY="$<TARGET_FILE:corral>")
add_dependencies(equivalence_test corral)
