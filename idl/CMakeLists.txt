# corral_idl: corral.idl compiled by Cyclone DDS idlc at build time into C (the
# generated corral.h/corral.c live in the build tree, nothing is committed),
# built once as a static library. ddsc is public: the generated header includes
# dds/dds.h and its descriptors reference ddsc's serializer.
idlc_generate(TARGET corral_idl_generated FILES ${CMAKE_CURRENT_SOURCE_DIR}/corral.idl)
add_library(corral_idl STATIC)
add_library(corral::idl ALIAS corral_idl)
target_link_libraries(corral_idl
  PUBLIC CycloneDDS::ddsc
  PRIVATE corral_idl_generated)
target_include_directories(corral_idl PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}>)
set_target_properties(corral_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)

# corral_ros2_idl: the ROS 2 messages of ros2_msgs.idl (rmw_cyclonedds's type
# names and wire format), compiled the same way.
idlc_generate(TARGET corral_ros2_idl_generated FILES ${CMAKE_CURRENT_SOURCE_DIR}/ros2_msgs.idl)
add_library(corral_ros2_idl STATIC)
add_library(corral::ros2_idl ALIAS corral_ros2_idl)
target_link_libraries(corral_ros2_idl
  PUBLIC CycloneDDS::ddsc
  PRIVATE corral_ros2_idl_generated)
target_include_directories(corral_ros2_idl PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}>)
set_target_properties(corral_ros2_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
