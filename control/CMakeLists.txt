# corral_control: convex geometry, the decentralized closure test (paper
# Sections 2-3), its exact oracle and the switched controller. Eigen and base
# (the time type in controller.h) are public; the oracle uses header-only
# Boost.Geometry privately.
add_library(corral_control
  src/geometry.cc
  src/footprint.cc
  src/closure.cc
  src/oracle.cc
  src/controller.cc)
add_library(corral::control ALIAS corral_control)
target_include_directories(corral_control PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(corral_control PUBLIC corral::base Eigen3::Eigen PRIVATE Boost::headers)
