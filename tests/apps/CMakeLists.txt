corral_add_test(apps cli LIBS GTest::gmock)
target_compile_definitions(cli_test PRIVATE
  CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CORRAL_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/scene/data")
corral_add_test(apps dataset_cli LIBS corral::datasets opencv_imgcodecs)
target_compile_definitions(dataset_cli_test PRIVATE CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
corral_add_test(apps dataset_rules LIBS GTest::gmock corral::datasets corral::perception corral::net)
target_compile_definitions(dataset_rules_test PRIVATE CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
corral_add_test(apps output_paths LIBS GTest::gmock)
target_compile_definitions(output_paths_test PRIVATE CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
corral_add_test(apps views LIBS GTest::gmock corral::datasets corral::pipeline corral::scene
                corral::perception LABELS slow)
target_compile_definitions(views_test PRIVATE CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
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
# The live battery (scripts/live-sweep): `corral world` and one `corral node
# --camera sim` per robot, the real pipeline in the loop, on scenarios the
# controller was not tuned on (ids neither 1..N nor in ring order, robots
# hidden behind the object), with the CPU oversubscribed and a node paused.
# Each run must reach the goal with no step of closure lost or claimed falsely.
# unicycle-4-square runs two seeds: its bodies slip sideways from the points
# they track, which let the object escape live until the controller led it
# (ForUnicycle).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  set(_live ${PROJECT_SOURCE_DIR}/tests/apps/data/live)
  set(_shipped ${PROJECT_SOURCE_DIR}/examples/scenarios)
  foreach(run
      "rectangle-4-circles|${_shipped}/rectangle-4-circles.yaml|--seed|1"
      "rectangle-4-circles-s2|${_shipped}/rectangle-4-circles.yaml|--seed|2"
      "adversary-4-nomad|${_shipped}/adversary-4-nomad.yaml|--seed|1|--trials|2"
      "unicycle-4-square|${_shipped}/unicycle-4-square.yaml|--seed|1|--trials|2"
      "pentagon-5-points|${_shipped}/pentagon-5-points.yaml|--seed|2|--trials|2"
      "triangle-3-rect|${_shipped}/triangle-3-rect.yaml|--seed|1"
      "triangle-3-rect-s3|${_shipped}/triangle-3-rect.yaml|--seed|3"
      "bar-8-mixed|${_live}/bar-8-mixed.yaml|--seed|1"
      "hexagon-4-shuffled-busy|${_live}/hexagon-4-shuffled.yaml|--seed|1|--busy|2"
      "octagon-6-hidden-paused|${_live}/octagon-6-hidden.yaml|--seed|1|--pause|14:8:1.5")
    string(REPLACE "|" ";" fields "${run}")
    list(POP_FRONT fields name scenario)
    add_test(NAME LiveBattery.${name}
      COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/live-sweep ${scenario}
              --trials 1 --corral $<TARGET_FILE:corral> --run-timeout 540 ${fields})
    set_tests_properties(LiveBattery.${name} PROPERTIES
      LABELS "apps;slow;live" RESOURCE_LOCK team_processes TIMEOUT 600)
  endforeach()
  # Twenty nodes and the world on the suite's two cores: 320x240 cameras keep
  # each node's step (render, detect, estimate 19 neighbours) inside the
  # world's step timeout; the battery's longest run by far.
  add_test(NAME LiveBattery.team-20-octagon
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/live-sweep
            ${_shipped}/team-20-octagon.yaml --trials 1 --corral $<TARGET_FILE:corral>
            --run-timeout 1080 --seed 1 --camera sim:320x240)
  set_tests_properties(LiveBattery.team-20-octagon PROPERTIES
    LABELS "apps;slow;live" RESOURCE_LOCK team_processes TIMEOUT 1140)
else()
  message(STATUS "python3 not found: the live battery (scripts/live-sweep) is left out")
endif()
corral_add_test(apps equivalence LIBS GTest::gmock yaml-cpp corral::net corral::pipeline LABELS slow
                LOCK team_processes)
target_compile_definitions(equivalence_test PRIVATE
  CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}" CORRAL_BINARY="$<TARGET_FILE:corral>")
add_dependencies(equivalence_test corral)
# The third-party-renderer chain: POV-Ray board views -> calibrate -> a team
# rendered by POV-Ray with the calibrated sensor.yaml -> replay (about 3 min
# of CPU; needs povray, skips without it but under CI=true).
corral_add_test(apps povray_chain LIBS GTest::gmock yaml-cpp corral::sim LABELS slow)
target_compile_definitions(povray_chain_test PRIVATE CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# A node driven as a ROS 2 system drives it (this test its camera driver and
# listener, on rt/ topics).
corral_add_test(apps ros2_node LIBS yaml-cpp corral::net corral::datasets LABELS slow
                LOCK team_processes)
target_compile_definitions(ros2_node_test PRIVATE
  CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}" CORRAL_BINARY="$<TARGET_FILE:corral>")
add_dependencies(ros2_node_test corral)
corral_add_test(apps mcap_cli LIBS GTest::gmock yaml-cpp LABELS slow)
target_compile_definitions(mcap_cli_test PRIVATE CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
corral_add_test(apps miscalibrated_lens LIBS corral::calib corral::sim yaml-cpp LABELS slow)
target_compile_definitions(miscalibrated_lens_test PRIVATE CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
