# fitter/board: the wire board and its dot code (exhaustive guarantee, JSON, SVG), and the
# bead phantom file. CTest names as before the move (Board.*, CellCode.*, Beads.*).
find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(board_test board_test.cpp)
target_link_libraries(board_test PRIVATE carm_board carm_sim GTest::gtest_main)
gtest_discover_tests(board_test)
add_executable(beads_test beads_test.cpp)
target_link_libraries(beads_test PRIVATE carm_board GTest::gtest_main)
gtest_discover_tests(beads_test DISCOVERY_TIMEOUT 30)
