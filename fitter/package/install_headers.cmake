# carm_fit_install_headers(SOURCE_ROOT STAGE DESTINATION HEADER...): installs the public
# fitter headers and every fitter header they include, transitively, under
# DESTINATION/carm/fit/, each `#include "module/x.hpp"` rewritten to
# `#include "carm/fit/module/x.hpp"`. Runs at install time (install(CODE) in CMakeLists.txt),
# so the copies are always those of the sources. A quoted include that is not a fitter header
# stops the install: an installed header may include only carm/fit headers and <...> ones.
# The install script runs under CMake's old default policies; the function keeps these.
cmake_policy(PUSH)
cmake_policy(VERSION 3.20)
function(carm_fit_install_headers source_root stage destination)
  set(queue ${ARGN})
  set(done "")
  while(queue)
    list(POP_FRONT queue header)
    if(header IN_LIST done)
      continue()
    endif()
    list(APPEND done ${header})
    if(NOT EXISTS "${source_root}/${header}")
      message(FATAL_ERROR "carm::fit install: the public header list names ${header}, "
                          "which is not a file under ${source_root}")
    endif()
    file(READ "${source_root}/${header}" text)
    get_filename_component(folder "${header}" DIRECTORY)
    string(REGEX MATCHALL "#[ \t]*include[ \t]*\"[^\"]+\"" includes "${text}")
    foreach(line IN LISTS includes)
      string(REGEX REPLACE ".*\"([^\"]+)\"" "\\1" included "${line}")
      if(NOT included MATCHES "/")  # beside the includer: the same folder once installed
        set(included "${folder}/${included}")
      endif()
      if(NOT EXISTS "${source_root}/${included}")
        message(FATAL_ERROR "carm::fit install: ${header} includes \"${included}\", which is "
                            "not a fitter header; an installed header may include only fitter "
                            "headers and <...> ones")
      endif()
      list(APPEND queue ${included})
    endforeach()
    string(REGEX REPLACE "(#[ \t]*include[ \t]*\")([a-z0-9_]+/)" "\\1carm/fit/\\2" text
           "${text}")
    file(WRITE "${stage}/carm/fit/${header}" "${text}")
    file(INSTALL DESTINATION "${destination}/carm/fit/${folder}" TYPE FILE
         FILES "${stage}/carm/fit/${header}")
  endwhile()
endfunction()
cmake_policy(POP)
