# corral_scene: scene files (docs/design.md, Formats) read with yaml-cpp, and their
# closure verdicts. yaml-cpp stays private: no public header includes it.
add_library(corral_scene
  src/scene.cc
  src/scene_closure.cc
  src/team.cc)
add_library(corral::scene ALIAS corral_scene)
target_include_directories(corral_scene PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(corral_scene PUBLIC corral::control PRIVATE yaml-cpp)
