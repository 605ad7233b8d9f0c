# corral_perception: camera models (unified/Mei, double sphere, pinhole-radtan)
# and calibration files. Eigen is public (the models are header templates);
# yaml-cpp stays private.
add_library(corral_perception
  src/camera_model.cc
  src/camchain.cc)
add_library(corral::perception ALIAS corral_perception)
target_include_directories(corral_perception PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(corral_perception PUBLIC Eigen3::Eigen PRIVATE yaml-cpp)
