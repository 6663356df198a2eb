# The third-party packages carm::fit links (fitter/CMakeLists.txt and fitter/package find
# the same ones); carmConfig.cmake includes this file when the fit component is asked for.
include(CMakeFindDependencyMacro)
find_dependency(Eigen3 3.3 NO_MODULE)
find_dependency(OpenCV COMPONENTS core imgproc calib3d imgcodecs)
find_dependency(NLopt)
find_dependency(cJSON)
find_dependency(DCMTK CONFIG)
find_dependency(ZLIB)
