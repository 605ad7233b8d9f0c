corral_add_test(perception camera_model LIBS opencv_core opencv_calib3d opencv_ccalib yaml-cpp)
target_compile_definitions(camera_model_test PRIVATE CORRAL_DATA_DIR="${CORRAL_DATA_DIR}")
corral_add_test(perception camchain LIBS opencv_core)
corral_add_test(perception bearing_covariance)
corral_add_test(perception mount)
corral_add_test(perception collar_detector LIBS corral::sim opencv_core opencv_imgproc)
corral_add_test(perception tag_detector LIBS corral::sim opencv_imgproc opencv_imgcodecs)
target_compile_definitions(tag_detector_test PRIVATE CORRAL_DATA_DIR="${CORRAL_DATA_DIR}")
corral_add_test(perception tag_tracking LIBS corral::sim opencv_imgproc opencv_imgcodecs)
corral_add_test(perception async_tag_detector LIBS corral::sim opencv_imgproc)
# The collar detector's private pre-test (perception/src/colour_prefilter.h).
corral_add_test(perception colour_prefilter LIBS opencv_imgproc corral::base)
target_include_directories(colour_prefilter_test PRIVATE ${CMAKE_SOURCE_DIR}/perception/src)
# The tag detector's private single-pixel grey level (perception/src/grey_level.h).
corral_add_test(perception grey_level LIBS opencv_imgproc)
target_include_directories(grey_level_test PRIVATE ${CMAKE_SOURCE_DIR}/perception/src)
# The tag detector's private row resampling (perception/src/view_resample.h).
corral_add_test(perception view_resample LIBS opencv_imgproc corral::base)
target_include_directories(view_resample_test PRIVATE ${CMAKE_SOURCE_DIR}/perception/src)
# The collar detector's private colour test (perception/src/colour_classify.h).
corral_add_test(perception colour_classify LIBS corral::base)
target_include_directories(colour_classify_test PRIVATE ${CMAKE_SOURCE_DIR}/perception/src)
# The collar model's range inversion (perception/src/falling_inverse.h).
corral_add_test(perception falling_inverse)
target_include_directories(falling_inverse_test PRIVATE ${CMAKE_SOURCE_DIR}/perception/src)
# The collar detector's private saturation and value table (perception/src/saturation_value.h).
corral_add_test(perception saturation_value)
target_include_directories(saturation_value_test PRIVATE ${CMAKE_SOURCE_DIR}/perception/src)
# The collar detector's private appearance model (perception/src/surface_moments.h).
corral_add_test(perception surface_moments LIBS corral::base)
target_include_directories(surface_moments_test PRIVATE ${CMAKE_SOURCE_DIR}/perception/src)
