# One GoogleTest binary per test file, labelled by module (corral_add_test).
add_subdirectory(control)
add_subdirectory(scene)
add_subdirectory(datasets)
add_subdirectory(sim)
add_subdirectory(perception)
add_subdirectory(estimation)
add_subdirectory(calib)
add_subdirectory(apps)
