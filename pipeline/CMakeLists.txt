# corral_pipeline: what runs on each robot, assembled from the modules: the
# team file turned into detector and estimator settings (eyes.h), one
# robot's loop of eyes, estimator, goal, controller and lost-neighbour
# policy (robot_pipeline.h), the camera sources behind `--camera`
# (frame_source.h), and the replay of a recorded dataset through one such
# loop per robot with its evaluation against ground truth (replay.h).
add_library(corral_pipeline
  src/eyes.cc
  src/frame_source.cc
  src/replay.cc
  src/robot_pipeline.cc
  src/sim_camera.cc)
add_library(corral::pipeline ALIAS corral_pipeline)
target_include_directories(corral_pipeline PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(corral_pipeline
  PUBLIC corral::base corral::perception corral::estimation corral::scene corral::control
         corral::datasets corral::sim opencv_core
  PRIVATE opencv_imgproc opencv_imgcodecs opencv_videoio)
