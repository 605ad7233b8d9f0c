# corral_apps: the subcommands of the `corral` tool as testable RunX()
# functions, and the `corral` executable. CLI11, cairo and the JSON writer
# stay private.
add_library(corral_apps
  src/calibrate_command.cc
  src/closure_command.cc
  src/dataset_command.cc
  src/detect_command.cc
  src/extrinsics_command.cc
  src/json_writer.cc
  src/keys_command.cc
  src/main_command.cc
  src/monitor_command.cc
  src/node_command.cc
  src/node_ros2.cc
  src/node_trace.cc
  src/record_command.cc
  src/render_command.cc
  src/replay_command.cc
  src/replay_pictures.cc
  src/simulate_command.cc
  src/tag_flags.cc
  src/world_command.cc)
add_library(corral::apps ALIAS corral_apps)
target_include_directories(corral_apps PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(corral_apps
  PUBLIC corral::scene corral::control corral::sim corral::calib
  PRIVATE corral::base corral::pipeline corral::net corral::datasets corral::viz CLI11::CLI11 yaml-cpp corral::perception opencv_imgcodecs opencv_imgproc
          opencv_videoio)
target_compile_definitions(corral_apps PRIVATE
  CORRAL_VERSION="${PROJECT_VERSION}"
  CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(corral main.cc)
target_link_libraries(corral PRIVATE corral::apps corral::base)
