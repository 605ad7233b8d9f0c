# corral_sim: the closed-loop Box2D simulator of `corral simulate`. Box2D
# stays private: the public header speaks only in corral types.
add_library(corral_sim
  src/world.cc)
add_library(corral::sim ALIAS corral_sim)
target_include_directories(corral_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(corral_sim PUBLIC corral::scene corral::control PRIVATE box2d::box2d)
