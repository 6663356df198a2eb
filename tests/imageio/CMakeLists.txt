find_package(GTest REQUIRED)
find_package(DCMTK REQUIRED CONFIG)  # the tests edit DICOM tags with DCMTK directly
find_package(ZLIB REQUIRED)          # and build PNG headers byte by byte
add_executable(imageio_test imageio_test.cpp image_files_test.cpp geometry_tags_test.cpp
                            readout_tags_test.cpp)
target_link_libraries(imageio_test PRIVATE carm_imageio opencv_imgcodecs DCMTK::dcmdata ZLIB::ZLIB
                      GTest::gtest_main)
target_compile_definitions(imageio_test PRIVATE CARM_SHARED_DIR="${CARM_SHARED_DIR}")
include(GoogleTest)
gtest_discover_tests(imageio_test)
