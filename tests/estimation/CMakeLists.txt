corral_add_test(estimation estimator)
# The estimator's private residuals (estimation/src/residuals.h).
corral_add_test(estimation residuals LIBS Ceres::ceres)
target_include_directories(residuals_test PRIVATE ${CMAKE_SOURCE_DIR}/estimation/src)
# BlockCovariances (estimation/src/covariance.h) against ceres::Covariance.
corral_add_test(estimation covariance LIBS Ceres::ceres)
target_include_directories(covariance_test PRIVATE ${CMAKE_SOURCE_DIR}/estimation/src)
# The seed search (estimation/src/seed.h) against a reference copy of it.
corral_add_test(estimation seed)
target_include_directories(seed_test PRIVATE ${CMAKE_SOURCE_DIR}/estimation/src)
corral_add_test(estimation goal_tracker)
# The cheaper path at team scale against the full solve.
corral_add_test(estimation team_scale)
