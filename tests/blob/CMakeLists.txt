# The blob writer, the C++ reader, the JSON twin, the Python decoder and the golden files.
if(CARM_BUILD_FITTER)
  find_package(GTest REQUIRED)
  find_package(Python3 COMPONENTS Interpreter)
  set(CARM_GOLDEN_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../golden/v1.0)
  set(CARM_GOLDEN_DIR_V1_1 ${CMAKE_CURRENT_SOURCE_DIR}/../golden/v1.1)
  set(CARM_GOLDEN_DIR_V1_2 ${CMAKE_CURRENT_SOURCE_DIR}/../golden/v1.2)
  set(CARM_BLOB_DUMP ${CMAKE_CURRENT_SOURCE_DIR}/../../tools/carm_blob_dump.py)

  add_executable(blob_test blob_test.cpp blob_limits_test.cpp conrad_test.cpp blob_flex_test.cpp)
  target_link_libraries(blob_test PRIVATE carm_blob carm_util carm_model cjson carm_runtime
                                          GTest::gtest_main)
  target_compile_definitions(blob_test PRIVATE CARM_GOLDEN_DIR="${CARM_GOLDEN_DIR}"
                                               CARM_GOLDEN_DIR_V1_1="${CARM_GOLDEN_DIR_V1_1}"
                                               CARM_SHARED_DIR="${CARM_SHARED_DIR}")
  include(GoogleTest)
  gtest_discover_tests(blob_test)

  add_executable(blob_verdicts blob_verdicts.cpp)
  target_link_libraries(blob_verdicts PRIVATE carm_blob carm_runtime)

  if(Python3_Interpreter_FOUND)
    # The independent decoder: validates every golden blob, agrees with the JSON twin and
    # with the golden vectors of reference_eval, rejects corrupt files with exit 1, and gives
    # the same verdict (and offset) as the C++ reader on thousands of re-CRC'd bit flips.
    add_test(NAME blob_dump_py
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/blob_dump_test.py
                     ${CARM_BLOB_DUMP} ${CARM_GOLDEN_DIR}
                     ${CMAKE_CURRENT_SOURCE_DIR}/../runtime/golden/golden_v1.c
                     $<TARGET_FILE:blob_verdicts>
                     ${CARM_GOLDEN_DIR_V1_1}
                     ${CMAKE_CURRENT_SOURCE_DIR}/../runtime/golden/golden_v1_1.c
                     ${CARM_GOLDEN_DIR_V1_2}
                     ${CMAKE_CURRENT_SOURCE_DIR}/../runtime/golden/golden_v1_2.c)
    set_tests_properties(blob_dump_py PROPERTIES SKIP_RETURN_CODE 77)

    # The three readers (C runtime, C++ reader, Python decoder) give the same accept /
    # reject verdict on every CRC-fixed corruption of every golden blob (bit flips, byte
    # substitutions, every value of every tag byte and META string byte), and the writer
    # refuses exactly the META strings the readers refuse.
    add_test(NAME blob_reader_verdicts
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/reader_verdicts_test.py
                     ${CARM_BLOB_DUMP} ${CARM_GOLDEN_DIR} $<TARGET_FILE:blob_verdicts>)
    set_tests_properties(blob_reader_verdicts PROPERTIES SKIP_RETURN_CODE 77)
    # The same for the 1.1 golden blobs (FLEX).
    add_test(NAME blob_reader_verdicts_v1_1
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/reader_verdicts_test.py
                     ${CARM_BLOB_DUMP} ${CARM_GOLDEN_DIR_V1_1} $<TARGET_FILE:blob_verdicts>)
    set_tests_properties(blob_reader_verdicts_v1_1 PROPERTIES SKIP_RETURN_CODE 77)
    # The same for the 1.2 golden blobs (read-outs mirrored in u and in v).
    add_test(NAME blob_reader_verdicts_v1_2
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/reader_verdicts_test.py
                     ${CARM_BLOB_DUMP} ${CARM_GOLDEN_DIR_V1_2} $<TARGET_FILE:blob_verdicts>)
    set_tests_properties(blob_reader_verdicts_v1_2 PROPERTIES SKIP_RETURN_CODE 77)
  else()
    message(STATUS "tests/blob: python3 not found, blob_dump_py not registered")
  endif()

  # The committed golden files must be what the generator writes today.
  add_test(NAME golden_up_to_date
           COMMAND ${CMAKE_COMMAND} -DGENERATOR=$<TARGET_FILE:carm-make-golden>
                   -DOUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/golden_regen
                   -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/../..
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_golden.cmake)
endif()
