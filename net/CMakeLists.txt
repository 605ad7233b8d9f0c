# corral_net: a thin C++ layer over Cyclone DDS's C API (RAII entities, typed
# readers and writers over the corral.idl types, QoS presets, waitsets, the
# loopback configuration), DDS Security (credentials made with OpenSSL's
# libcrypto, kept private) and the FrameDetections <-> Observations conversion
# with its receiver-side validation; camera frames for recording (datasets'
# CameraSensor travels with them); a robot's share of the observations with
# fault injection (observation_share.h); the endpoint bundles of a robot's node and
# of a team's listeners (robot_endpoints.h) and both halves of the
# world/robot lockstep (lockstep.h); ROS 2's messages, names and QoS (ros2.h,
# over corral_ros2_idl, decoding images with OpenCV). corral_idl (and so ddsc) is public: the
# headers take the generated C types; perception is public for detection.h.
add_library(corral_net
  src/entity.cc
  src/qos.cc
  src/loopback.cc
  src/observations.cc
  src/liveness.cc
  src/status.cc
  src/world_truth.cc
  src/estimate.cc
  src/camera_image.cc
  src/robot_endpoints.cc
  src/lockstep.cc
  src/observation_share.cc
  src/credentials.cc
  src/security.cc
  src/ros2.cc)
add_library(corral::net ALIAS corral_net)
target_include_directories(corral_net PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(corral_net
  PUBLIC corral::base corral::idl corral::ros2_idl corral::perception corral::control corral::estimation corral::datasets
         Eigen3::Eigen)
target_link_libraries(corral_net PRIVATE OpenSSL::Crypto opencv_imgproc opencv_imgcodecs)
# Cyclone loads its security plugins at run time; Debian keeps them off the
# library path, so participants name them by the full path CycloneDDS exports.
target_compile_definitions(corral_net PRIVATE
  CORRAL_DDS_SECURITY_AUTH="$<TARGET_FILE:CycloneDDS::dds_security_auth>"
  CORRAL_DDS_SECURITY_AC="$<TARGET_FILE:CycloneDDS::dds_security_ac>"
  CORRAL_DDS_SECURITY_CRYPTO="$<TARGET_FILE:CycloneDDS::dds_security_crypto>")
