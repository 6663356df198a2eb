# Command-line front ends, the simulator and the blob decoder.
if(CARM_BUILD_FITTER)
  add_subdirectory(cli_options) # usage_error / number, shared by the tools' mains
  add_subdirectory(detect_options) # the detection flags of carm-detect and carm-fit
  add_subdirectory(carm_fit)   # carm-fit, the calibration command line
  add_subdirectory(sim)        # carm_sim, the simulator library
  add_subdirectory(carm_sim)   # carm-sim, its command line
  add_subdirectory(xray_sim)   # carm_xray_sim renderer + carm-xray-sim
  add_subdirectory(carm_detect) # carm-detect, images -> dataset
  add_subdirectory(board)      # carm-board, the default board JSON and SVG
  add_subdirectory(import_projtable) # carm-import-projtable, a real C-arm's geometry (CONRAD)
  add_subdirectory(carm_check) # carm-check (a calibration against new views) + carm_verify
  add_subdirectory(carm_diff)  # carm-diff, where two models disagree
  add_subdirectory(carm_export) # carm-export, a model as RTK XML, CONRAD projtable, CSV, JSON
endif()
add_subdirectory(golden)       # carm-make-golden, the golden vectors of the blob format
if(NOT CMAKE_SYSTEM_NAME STREQUAL "Generic")
  add_subdirectory(carm_query) # carm-query, evaluates a .carm model (C99, runtime only)
endif()
