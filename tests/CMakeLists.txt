# Every test runs through CTest. One folder per component under test.
if(CARM_BUILD_FITTER)
  find_package(GTest REQUIRED)  # GoogleTest for the C++ tests; the runtime uses its own C99 harness
endif()
if(CARM_BUILD_FITTER)
  add_subdirectory(imageio)  # DICOM and PNG input
  add_subdirectory(detect)   # board code, renderer, detection vs truth
  add_subdirectory(init)     # initialize() and estimate_focal_law()
  add_subdirectory(dataset)  # read_dataset / write_dataset
  add_subdirectory(sim)      # the simulator and carm-sim
  add_subdirectory(truth)    # the truth file (reader and writer) and the error against truth
endif()
add_subdirectory(targets)  # cross builds under qemu, must-fail tests, sanitizer build
if(CARM_BUILD_FITTER)
  add_subdirectory(cli)      # carm-fit: arguments, report, truth metric, end to end
  add_subdirectory(robustness) # the generated bad-input suite across every tool
endif()
add_subdirectory(runtime)  # the C99 runtime: golden vectors, validation, fuzz corpus, carm-query
add_subdirectory(python)   # import carm: the Python package over the runtime (needs the venv)
add_subdirectory(blob)     # .carm writer/reader, JSON twin, Python decoder, golden files (guards itself)
add_subdirectory(architecture) # the layering: each target links exactly what it includes
if(CARM_BUILD_FITTER)
  add_subdirectory(util)     # fitter/util: SHA-256, hex, UTF-8, output sets
  add_subdirectory(geometry) # fitter/geometry: rotations, rigid transforms, rays, lattices
  add_subdirectory(model)    # fitter/model: reference_eval against blob-format section 5
  add_subdirectory(json)     # fitter/json: strict RFC 8259 before cJSON parses
  add_subdirectory(board)    # fitter/board: wire board, dot code, bead phantom file
  add_subdirectory(solve)    # the block LM engine: values, Schur vs dense, FD checker
  add_subdirectory(calib)    # calibrate(): gradients, values, acceptance against the simulator
  add_subdirectory(plot)     # the SVG fit report: cells, curves, escaping, XML well-formedness
  add_subdirectory(realdata) # the fit against a real C-arm's geometry (CONRAD projTable)
  add_subdirectory(check)    # carm-check and carm-diff: simulator truth, command lines
  add_subdirectory(export)   # carm-export: formats, bad inputs, RTK reading the export
  add_subdirectory(package)  # carm::fit installed and used by a separate CMake project
endif()
