# IDL files compiled by Cyclone DDS idlc at build time into C (the generated
# headers and sources live in the build tree, nothing is committed), each
# built once as a static library. ddsc is public: the generated headers
# include dds/dds.h and their descriptors reference ddsc's serializer.

# corral_idl_library(NAME IDL): the static library NAME (alias corral::NAME
# without its corral_ prefix) of the types in IDL.
function(corral_idl_library name idl)
  string(REGEX REPLACE "^corral_" "" short "${name}")
  idlc_generate(TARGET ${name}_generated FILES ${CMAKE_CURRENT_SOURCE_DIR}/${idl})
  add_library(${name} STATIC)
  add_library(corral::${short} ALIAS ${name})
  target_link_libraries(${name}
    PUBLIC CycloneDDS::ddsc
    PRIVATE ${name}_generated)
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}>)
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

# corral_idl: the team's own messages (corral.idl).
corral_idl_library(corral_idl corral.idl)
# corral_ros2_idl: the ROS 2 messages of ros2_msgs.idl (rmw_cyclonedds's type
# names and wire format).
corral_idl_library(corral_ros2_idl ros2_msgs.idl)
