# The phantom: board description (JSON), its dot code, the default paper board, SVG.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(cJSON REQUIRED)
add_library(carm_board STATIC board.cpp cell_code.cpp json_fields.cpp beads.cpp bead_volume.cpp)
target_sources(carm_board PRIVATE dewarp_plate.cpp)  # the dewarp plate (issue 12)
add_library(carm::board ALIAS carm_board)
target_include_directories(carm_board PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(carm_board PUBLIC cxx_std_17)
target_link_libraries(carm_board PUBLIC Eigen3::Eigen PRIVATE carm_json cjson carm_util
                      carm_geometry)
