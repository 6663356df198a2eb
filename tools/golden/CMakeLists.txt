# carm-make-golden: writes the golden blobs (tests/golden/v1.0) and the runtime's golden
# vectors (tests/runtime/golden/golden_v1.c). Needs the fitter libraries.
if(CARM_BUILD_FITTER)
  add_executable(carm-make-golden make_golden.cpp)
  target_link_libraries(carm-make-golden PRIVATE carm_blob carm_model carm_util)
endif()
