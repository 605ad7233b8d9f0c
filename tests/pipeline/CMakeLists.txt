corral_add_test(pipeline pipeline LIBS corral::pipeline corral::datasets)
target_compile_definitions(pipeline_test PRIVATE CORRAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
