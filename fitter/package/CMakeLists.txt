# carm::fit, the fitter as one installable library: find_package(carm COMPONENTS fit), then
# target_link_libraries(app carm::fit), and #include "carm/fit/calib/calibrate.hpp" (also
# dataset/dataset.hpp, model/model.hpp, blob/blob.hpp, detect/detect.hpp, board/board.hpp).
#
# One static archive made of the modules' object files ($<TARGET_OBJECTS> of their static
# libraries), rather than the twelve module libraries installed under the export set: a
# user links one target and one file, the modules stay internal (no carm::calib,
# carm::solve names to keep stable), and nothing is compiled twice. The modules' own
# CMakeLists.txt stay as they are; this folder only collects them.
include(GNUInstallDirs)
# Imported targets are directory-scoped: find here too what imageio finds in its folder
# (fitter/CMakeLists.txt finds Eigen, OpenCV, NLopt and cJSON for every module).
find_package(DCMTK REQUIRED CONFIG)
find_package(ZLIB REQUIRED)

# Every module the public headers' functions reach (truth and plot are the tools' and the
# tests'; they stay out).
set(CARM_FIT_MODULES geometry util json model dataset imageio board init solve blob detect calib)
# The headers a user includes; the install copies them and every fitter header they include.
set(CARM_FIT_PUBLIC_HEADERS dataset/dataset.hpp calib/calibrate.hpp model/model.hpp
    blob/blob.hpp detect/detect.hpp board/board.hpp)

set(_objects "")
set(_module_targets "")
foreach(m IN LISTS CARM_FIT_MODULES)
  list(APPEND _objects $<TARGET_OBJECTS:carm_${m}>)
  list(APPEND _module_targets carm_${m})
endforeach()
# The third-party libraries the modules link (Eigen, OpenCV, NLopt, cJSON, DCMTK, zlib), read
# from the modules themselves so that a dependency a module adds reaches carm::fit too.
set(_third_party "")
foreach(t IN LISTS _module_targets)
  get_target_property(_links ${t} LINK_LIBRARIES)
  foreach(l IN LISTS _links)
    if(l AND NOT l IN_LIST _module_targets AND NOT l MATCHES "^carm_")
      list(APPEND _third_party ${l})
    endif()
  endforeach()
endforeach()
list(REMOVE_DUPLICATES _third_party)

add_library(carm_fit STATIC ${_objects})
add_library(carm::fit ALIAS carm_fit)
set_target_properties(carm_fit PROPERTIES EXPORT_NAME fit LINKER_LANGUAGE CXX)
target_compile_features(carm_fit INTERFACE cxx_std_17)
target_include_directories(carm_fit INTERFACE $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The public headers include <Eigen/...> and <opencv2/core.hpp>; the rest is link-only.
target_link_libraries(carm_fit PUBLIC Eigen3::Eigen opencv_core PRIVATE ${_third_party})

set(CARM_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/carm)  # = the runtime's package folder
install(TARGETS carm_fit EXPORT carmFitTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(EXPORT carmFitTargets NAMESPACE carm:: DESTINATION ${CARM_CMAKE_DIR})
# The packages carmConfig.cmake finds for the fit component (the same as above).
install(FILES carmFitDependencies.cmake DESTINATION ${CARM_CMAKE_DIR})
# The headers, under include/carm/fit/ with their includes rewritten (install_headers.cmake):
# the source tree keeps its "module/x.hpp" paths, the installed tree cannot clash.
install(CODE "include(\"${CMAKE_CURRENT_SOURCE_DIR}/install_headers.cmake\")
carm_fit_install_headers(\"${CMAKE_CURRENT_SOURCE_DIR}/..\" \"${CMAKE_CURRENT_BINARY_DIR}/include\"
  \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_INCLUDEDIR}\" ${CARM_FIT_PUBLIC_HEADERS})")
