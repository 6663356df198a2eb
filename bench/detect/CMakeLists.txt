add_executable(carm_bench_detect bench_detect.cpp)
target_link_libraries(carm_bench_detect PRIVATE carm_detect carm_xray_sim carm_sim carm_board opencv_calib3d opencv_imgproc)
# Detection under other renderers' and real systems' conditions (issue 11): a table per
# condition. Not a test: `cmake --build build --target bench_detect_conditions`.
add_custom_target(bench_detect_conditions
  COMMAND ${CARM_VENV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/conditions.py
          --bin $<TARGET_FILE_DIR:carm-detect> --work ${CMAKE_BINARY_DIR}/bench_conditions --fit
  DEPENDS carm-sim carm-xray-sim carm-detect carm-fit carm-board
  USES_TERMINAL
  COMMENT "bench/detect/conditions.py: detection under the conditions of issue 11")
# Bead plates: centres, labels, the perspective offset, blob speed (bench/RESULTS.md).
add_executable(carm_bench_plates bench_plates.cpp)
target_link_libraries(carm_bench_plates PRIVATE carm_detect carm_xray_sim carm_sim carm_board opencv_features2d opencv_imgproc)
add_custom_target(bench_plate_m1
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/plate_m1.sh $<TARGET_FILE_DIR:carm-detect> ${CMAKE_BINARY_DIR}/bench_plate_m1
  DEPENDS carm-board carm-xray-sim carm-detect carm-fit
  USES_TERMINAL
  COMMENT "bench/detect/plate_m1.sh: images of the sphere plate -> M1 against truth")
add_executable(carm_bench_plate_dewarp bench_plate_dewarp.cpp)
target_link_libraries(carm_bench_plate_dewarp PRIVATE carm_detect carm_xray_sim carm_board opencv_calib3d)
# Images behind the realistic intensifier -> M1 against truth, plate dewarp vs 5-term vs
# none: `cmake --build build --target bench_plate_dewarp_m1` (about 5 minutes).
add_custom_target(bench_plate_dewarp_m1
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/plate_dewarp_m1.sh $<TARGET_FILE_DIR:carm-detect> ${CMAKE_BINARY_DIR}/bench_plate_dewarp_m1
  DEPENDS carm-xray-sim carm-detect carm-fit
  USES_TERMINAL)
# The 3-D bead phantom's labelling and its M1 (bench/RESULTS.md, "3-D bead phantoms").
add_executable(carm-bench-beads3d bench_beads3d.cpp)
target_include_directories(carm-bench-beads3d PRIVATE ${PROJECT_SOURCE_DIR}/tests/detect)
target_link_libraries(carm-bench-beads3d PRIVATE carm_detect carm_board carm_sim carm_calib carm_truth carm_xray_sim)
