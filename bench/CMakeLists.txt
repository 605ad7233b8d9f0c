# Google Benchmarks; each measures against a peer baseline in the same binary.
add_executable(closure_bench closure_bench.cc)
target_link_libraries(closure_bench PRIVATE corral::control benchmark::benchmark)
add_executable(sim_bench sim_bench.cc)
target_link_libraries(sim_bench PRIVATE corral::sim corral::control benchmark::benchmark)
add_executable(camera_bench camera_bench.cc)
target_link_libraries(camera_bench PRIVATE corral::perception benchmark::benchmark opencv_core opencv_ccalib)
add_executable(render_bench render_bench.cc)
target_link_libraries(render_bench PRIVATE corral::sim opencv_imgproc benchmark::benchmark)
