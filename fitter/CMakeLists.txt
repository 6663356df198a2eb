# The offline fitter: C++17 libraries, one folder per job. Applications live in tools/.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d imgcodecs)
find_package(NLopt REQUIRED)
find_package(cJSON REQUIRED)

add_subdirectory(model)    # model types and the Eigen reference evaluation
