corral_add_test(perception camera_model LIBS opencv_core opencv_calib3d opencv_ccalib)
corral_add_test(perception camchain LIBS opencv_core)
corral_add_test(perception collar_detector LIBS corral::sim corral::calib opencv_core)
corral_add_test(perception tag_detector LIBS corral::sim corral::calib opencv_imgproc opencv_imgcodecs)
target_compile_definitions(tag_detector_test PRIVATE CORRAL_DATA_DIR="${CORRAL_DATA_DIR}")
corral_add_test(perception tag_tracking LIBS corral::sim corral::calib opencv_imgproc opencv_imgcodecs)
# The collar detector's private pre-test (perception/src/colour_prefilter.h).
corral_add_test(perception colour_prefilter)
target_include_directories(colour_prefilter_test PRIVATE ${CMAKE_SOURCE_DIR}/perception/src)
