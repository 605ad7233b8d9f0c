# corral_datasets: the recorded-dataset format (docs/design.md, Formats): read,
# write, check; its frames decoded ahead on a thread (frame_reader.h), and MCAP
# files with ROS 2 CDR messages (mcap.h, ros2_messages.h). base (stamps, the
# read-ahead queue), control (Pose2) and OpenCV's core (frames are cv::Mat)
# are public; yaml-cpp, libdeflate and zlib (the frames' own PNG decoder,
# src/png_rgb.h; zlib also for MCAP's CRC-32) are private.
add_library(corral_datasets
  src/dataset.cc
  src/frame_reader.cc
  src/mcap_dataset.cc
  src/mcap_format.cc
  src/mcap_messages.cc
  src/png_rgb.cc
  src/writer.cc)
add_library(corral::datasets ALIAS corral_datasets)
target_include_directories(corral_datasets PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(corral_datasets
  PUBLIC corral::base corral::control opencv_core
  PRIVATE corral::perception corral::scene opencv_imgcodecs yaml-cpp PkgConfig::LIBDEFLATE
          ZLIB::ZLIB)
