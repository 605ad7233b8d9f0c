# Google Benchmarks; each measures against a peer baseline in the same binary.
add_executable(closure_bench closure_bench.cc)
target_link_libraries(closure_bench PRIVATE corral::control benchmark::benchmark)
