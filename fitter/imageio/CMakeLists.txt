# Image input: PNG/TIFF through OpenCV, DICOM through DCMTK.
find_package(DCMTK REQUIRED CONFIG)
find_package(ZLIB REQUIRED)  # CRC-32 of a PNG header
add_library(carm_imageio STATIC imageio.cpp image_header.cpp image_folder.cpp geometry_tags.cpp)
add_library(carm::imageio ALIAS carm_imageio)
target_include_directories(carm_imageio PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_imageio PUBLIC cxx_std_17)
target_link_libraries(carm_imageio PUBLIC opencv_core carm_geometry PRIVATE opencv_imgcodecs opencv_imgproc ZLIB::ZLIB carm_util carm_dataset
                      DCMTK::dcmdata DCMTK::dcmjpeg DCMTK::dcmjpls DCMTK::dcmimgle)
