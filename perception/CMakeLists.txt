# corral_perception: camera models (unified/Mei, double sphere, pinhole-radtan),
# calibration files, the down-looking camera mount, the AprilTag and
# colour-collar detectors. Eigen is public (the models are header templates),
# so is opencv_core (the detectors take a cv::Mat); base (the asynchronous
# whole tag search's queues), yaml-cpp, opencv_imgproc, apriltag and the
# threads of the view and whole tag searches stay private.
find_package(Threads REQUIRED)
add_library(corral_perception
  src/camera_model.cc
  src/camchain.cc
  src/mount.cc
  src/apriltag_library.cc
  src/tag_detector.cc
  src/async_tag_detector.cc
  src/collar_detector.cc)
add_library(corral::perception ALIAS corral_perception)
target_include_directories(corral_perception PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(corral_perception
  PUBLIC Eigen3::Eigen opencv_core
  PRIVATE corral::base yaml-cpp opencv_imgproc apriltag::apriltag Threads::Threads)
