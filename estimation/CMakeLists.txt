# corral_estimation: multi-eyed stereo (paper Section 6): each robot's Ceres
# estimate of its neighbours' and the object's planar poses from shared
# bearings, the linear-triangulation baseline, and synthetic detections for
# tests and benchmarks. Eigen, base (stamps), perception (detection.h) and
# control (ObjectEstimate, Pose2) are public; Ceres is private.
add_library(corral_estimation
  src/observations.cc
  src/estimator.cc
  src/residuals.cc
  src/covariance.cc
  src/seed.cc
  src/triangulation.cc
  src/synthetic.cc
  src/goal_tracker.cc)
add_library(corral::estimation ALIAS corral_estimation)
target_include_directories(corral_estimation PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(corral_estimation
  PUBLIC Eigen3::Eigen corral::base corral::perception corral::control
  PRIVATE Ceres::ceres)
