# corral_control: convex geometry, the decentralized closure test (paper
# Sections 2-3) and its exact oracle. Eigen is the only public dependency; the
# oracle uses header-only Boost.Geometry privately.
add_library(corral_control
  src/geometry.cc
  src/footprint.cc
  src/closure.cc
  src/oracle.cc
  src/controller.cc)
add_library(corral::control ALIAS corral_control)
target_include_directories(corral_control PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(corral_control PUBLIC Eigen3::Eigen PRIVATE Boost::headers)
