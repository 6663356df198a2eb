# The fitter against a real C-arm's calibrated geometry (CONRAD projTable in
# ${CARM_SHARED_DIR}/data); skips when the shared data is absent.
include(GoogleTest)
add_executable(realdata_test realdata_test.cpp import_protocols_test.cpp)
target_link_libraries(realdata_test PRIVATE carm_projtable carm_calib carm_truth carm_dataset
                      carm_model GTest::gtest_main)
target_compile_definitions(realdata_test PRIVATE CARM_SHARED_DIR="${CARM_SHARED_DIR}"
                           CARM_IMPORT_EXE="$<TARGET_FILE:carm-import-projtable>")
add_dependencies(realdata_test carm-import-projtable)
gtest_discover_tests(realdata_test TEST_PREFIX "realdata." DISCOVERY_TIMEOUT 30
                     PROPERTIES TIMEOUT 120)

# The benchmark's camera table, DLT cameras and matrix metric on hand-computable cases
# (no shared data).
add_executable(camera_baselines_test camera_baselines_test.cpp)
target_link_libraries(camera_baselines_test PRIVATE carm_projtable_baselines GTest::gtest_main)
gtest_discover_tests(camera_baselines_test TEST_PREFIX "realdata." DISCOVERY_TIMEOUT 30)
