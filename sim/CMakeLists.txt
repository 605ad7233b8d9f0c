# corral_sim: the closed-loop Box2D simulator of `corral simulate` and the
# omnidirectional camera renderer. Box2D and AprilTag stay private; the
# renderer's public header speaks in corral types, camera models and cv::Mat.
add_library(corral_sim
  src/renderer.cc
  src/world.cc)
add_library(corral::sim ALIAS corral_sim)
target_include_directories(corral_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(corral_sim
  PUBLIC corral::scene corral::control corral::perception opencv_core
  PRIVATE box2d::box2d opencv_imgproc apriltag::apriltag apriltag::apriltag-utils)
