# corral_sim: the closed-loop Box2D simulator of `corral simulate` and the
# omnidirectional camera renderer, and the POV-Ray scene writer (povray runs
# as a subprocess, found on PATH at run time). Box2D and AprilTag stay
# private; the public headers speak in corral types, camera models and cv::Mat.
add_library(corral_sim
  src/povray.cc
  src/renderer.cc
  src/tag_family.cc
  src/world.cc)
add_library(corral::sim ALIAS corral_sim)
target_include_directories(corral_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(corral_sim
  PUBLIC corral::scene corral::control corral::perception corral::calib opencv_core
  PRIVATE corral::base box2d::box2d opencv_imgproc opencv_imgcodecs apriltag::apriltag apriltag::apriltag-utils)
