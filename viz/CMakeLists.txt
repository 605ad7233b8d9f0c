# corral_viz: figures of the closure test and of runs (cairo, PNG and SVG),
# and MP4 video through ffmpeg (video.h). Cairo stays
# private: the public header speaks only in corral types.
add_library(corral_viz
  src/closure_plot.cc
  src/figure.cc
  src/output_path.cc
  src/trajectory_plot.cc
  src/video.cc)
add_library(corral::viz ALIAS corral_viz)
target_include_directories(corral_viz PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(corral_viz PUBLIC corral::sim corral::scene corral::control PRIVATE Cairo::Cairo)
