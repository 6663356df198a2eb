# Control-point detection: wire crossings, grid topology, dot-code labels.
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d)
add_library(carm_detect STATIC detect.cpp blobs.cpp plate_label.cpp plate_view.cpp dewarp_points.cpp flatten.cpp crossings.cpp grid.cpp code.cpp dewarp.cpp border.cpp scale.cpp search.cpp
            bead_match3d.cpp volume_view.cpp)
target_sources(carm_detect PRIVATE plate_dewarp.cpp lattice_label.cpp plate_image_dewarp.cpp)  # dewarp plate (issue 12)
add_library(carm::detect ALIAS carm_detect)
target_include_directories(carm_detect PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_detect PUBLIC cxx_std_17)
target_link_libraries(carm_detect PUBLIC carm_board carm_dataset carm_geometry carm_imageio opencv_core
                      PRIVATE opencv_imgproc opencv_calib3d carm_util)
# sqrt without errno: the per-pixel Hessian loops vectorise (no result changes; nothing here reads errno).
target_compile_options(carm_detect PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-fno-math-errno>)
