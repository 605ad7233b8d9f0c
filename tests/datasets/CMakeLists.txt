corral_add_test(datasets dataset LIBS opencv_imgcodecs)
corral_add_test(datasets frame_reader LIBS opencv_imgcodecs)
