# carm-export (docs/export.md): its RTK geometry, the formats end to end, and the RTK
# export read back by RTK 2.7 itself (in the project venv; skipped without it).
find_package(Python3 COMPONENTS Interpreter)

if(TARGET carm_export)
  add_executable(rtk_geometry_test rtk_geometry_test.cpp)
  target_link_libraries(rtk_geometry_test PRIVATE carm_export GTest::gtest_main)
  gtest_discover_tests(rtk_geometry_test PROPERTIES LABELS export)
endif()

if(Python3_Interpreter_FOUND AND TARGET carm-export AND TARGET carm-sim AND TARGET carm-fit
   AND TARGET carm-query AND TARGET carm-import-projtable)
  set(_dump ${PROJECT_SOURCE_DIR}/tools/carm_blob_dump.py)
  foreach(case formats projtable_roundtrip mirrored bad_trajectory domain usage refused_outputs
               bad_model)
    add_test(NAME export_e2e_${case}
             COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/export_e2e.py ${case}
                     --bin $<TARGET_FILE_DIR:carm-export> --blob-dump ${_dump}
                     --work ${CMAKE_CURRENT_BINARY_DIR}/work)
    set_tests_properties(export_e2e_${case} PROPERTIES LABELS "export;cli" TIMEOUT 120)
  endforeach()
  # RTK reads the export; exit 77 (skipped, with the reason) without the venv or itk-rtk.
  add_test(NAME export_rtk_vs_rtk
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/rtk_check.py
                   --bin $<TARGET_FILE_DIR:carm-export> --blob-dump ${_dump}
                   --python ${CARM_VENV_PYTHON} --work ${CMAKE_CURRENT_BINARY_DIR}/rtk_work)
  set_tests_properties(export_rtk_vs_rtk PROPERTIES LABELS export TIMEOUT 600
                       SKIP_RETURN_CODE 77)
  # FDK of small spheres with carm's M3 geometry vs the Dumay geometry (bench/export,
  # docs/export.md): M3's reconstruction must be the sharper; 77 (skipped) without the venv.
  add_test(NAME export_fdk_sharpness
           COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/bench/export/fdk_sharpness.py
                   --bin $<TARGET_FILE_DIR:carm-export> --python ${CARM_VENV_PYTHON}
                   --min-gain 1.1 --work ${CMAKE_CURRENT_BINARY_DIR}/fdk_work)
  set_tests_properties(export_fdk_sharpness PROPERTIES LABELS export TIMEOUT 900
                       SKIP_RETURN_CODE 77)
else()
  message(STATUS "tests/export: the end-to-end tests need python3 and the carm tools")
endif()
