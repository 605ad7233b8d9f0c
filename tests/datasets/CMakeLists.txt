corral_add_test(datasets dataset LIBS opencv_imgcodecs)
