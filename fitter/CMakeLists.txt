# The offline fitter: C++17 libraries, one folder per job. Applications live in tools/.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d imgcodecs)
find_package(NLopt REQUIRED)
find_package(cJSON REQUIRED)

add_subdirectory(geometry) # rotations, rigid transforms, projection, rays, lattices
add_subdirectory(json)     # strict JSON for every input file: check, then cJSON parses
add_subdirectory(model)    # model types and the Eigen reference evaluation
add_subdirectory(dataset)  # the dataset file format, read and write
add_subdirectory(imageio)  # PNG/TIFF/DICOM input
add_subdirectory(truth)    # error of a fit against a simulated C-arm (tests, carm-fit --truth)
add_subdirectory(init)     # initial values (Zhang, (10)-(21)) and the plate focal law
add_subdirectory(util)     # SHA-256, hex, atomic file writes
add_subdirectory(blob)     # the .carm blob writer, reader and JSON twin
add_subdirectory(solve)    # the block-sparse Levenberg-Marquardt engine
add_subdirectory(calib)    # calibrate(): the models, robustness, CV, uncertainty, axis check
add_subdirectory(board)    # the phantom board: JSON, dot code, SVG
add_subdirectory(detect)   # crossing detection, grid topology, dot-code labels
add_subdirectory(plot)     # the fit report as one SVG page (residual grid, LM log, axis check)
add_subdirectory(package)  # carm::fit: the modules above as one installed library
