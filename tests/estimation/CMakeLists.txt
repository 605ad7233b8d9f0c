corral_add_test(estimation estimator)
