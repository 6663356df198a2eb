# carm's version has one home: include/carm/carm.h's CARM_VERSION_MAJOR/MINOR/PATCH (the
# runtime's carm_version() reports them). This sets CARM_HEADER_VERSION ("M.m.p") from it,
# for project(carm VERSION ...), the runtime's package files and the fitter's provenance.
file(STRINGS ${CMAKE_CURRENT_LIST_DIR}/../include/carm/carm.h _carm_version_lines
     REGEX "^#define CARM_VERSION_(MAJOR|MINOR|PATCH) ")
set(_carm_header_version "")
foreach(_part MAJOR MINOR PATCH)
  string(REGEX MATCH "CARM_VERSION_${_part} ([0-9]+)" _m "${_carm_version_lines}")
  list(APPEND _carm_header_version "${CMAKE_MATCH_1}")
endforeach()
list(JOIN _carm_header_version "." CARM_HEADER_VERSION)
