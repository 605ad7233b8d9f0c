# corral_calib: calibration targets (Kalibr target YAML, checkerboard and
# aprilgrid detection) and intrinsic calibration with Ceres. OpenCV is public
# (target.h takes a cv::Mat); Ceres and yaml-cpp stay private. The AprilTag
# library is reached through corral_perception's AprilTagLibrary owner. The
# images of DetectInImages are read with opencv_imgcodecs on std::threads.
find_package(Threads REQUIRED)
add_library(corral_calib
  src/target.cc
  src/calibrate.cc
  src/extrinsics.cc)
add_library(corral::calib ALIAS corral_calib)
target_include_directories(corral_calib PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(corral_calib
  PUBLIC corral::perception opencv_core
  PRIVATE opencv_imgproc opencv_imgcodecs opencv_calib3d Ceres::ceres yaml-cpp Threads::Threads)
