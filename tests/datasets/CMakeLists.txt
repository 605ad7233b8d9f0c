corral_add_test(datasets dataset LIBS opencv_imgcodecs)
corral_add_test(datasets frame_reader LIBS opencv_imgcodecs)
corral_add_test(datasets png_rgb LIBS opencv_imgcodecs opencv_imgproc ZLIB::ZLIB)
target_compile_definitions(png_rgb_test PRIVATE CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
